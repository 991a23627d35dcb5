//! The samples a [`PathHistory`](super::PathHistory) keeps, in chunks shared by every history
//! of the process that heard the same samples.
//!
//! Every follower of the trail law keeps the root's path from its slot to the newest sample
//! relayed to it, and a robot deep in a large formation is tens of seconds of path behind the
//! root: 10,000 histories of their own grew by 0.54 GB a simulated second. Yet without loss
//! every follower hears the same samples, one hop later per level, and computes the same arc
//! lengths from them. So the samples are kept in chunks of [`CHUNK`], the first one aligned on
//! its sample's tick (so that the chunks of a history that heard a sample every tick cover the
//! same ticks in every history), and a full chunk is looked up in one table of the process ([`intern`]): a follower
//! that heard the same samples with the same arc lengths, bit for bit, takes the chunk already
//! kept instead of its own. What a history reads is the same bits either way; only where they
//! live changes. A follower that lost a sample (a lossy link, a joiner that started late)
//! keeps chunks of its own, as before.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, Weak};

use crate::controller::ReferenceSample;

/// Samples a chunk holds.
pub(super) const CHUNK: usize = 128;

/// A relayed sample with its arc length along the path.
#[derive(Clone, Copy, Debug)]
pub(super) struct Kept {
    pub sample: ReferenceSample,
    /// Arc length from the first sample heard, in m.
    pub s: f64,
}

impl Kept {
    /// The numbers of the sample, as bits (`-0.0` and `0.0` differ, a NaN equals itself).
    fn bits(&self) -> [u64; 7] {
        let m = &self.sample;
        [
            m.tick,
            m.x.to_bits(),
            m.y.to_bits(),
            m.theta.to_bits(),
            m.v.to_bits(),
            m.w.to_bits(),
            self.s.to_bits(),
        ]
    }
}

/// Samples are equal when their numbers are the same bits: what a history reads from a chunk
/// of another history is then exactly what it would have read from its own.
impl PartialEq for Kept {
    fn eq(&self, other: &Self) -> bool {
        self.bits() == other.bits()
    }
}

/// The kept samples, oldest first: full chunks (shared where another history of the process
/// holds the same), the one being filled, and how many of the first chunk's places hold no
/// sample kept. Chunks cover ticks `j CHUNK .. (j + 1) CHUNK` of a history that heard a sample
/// every tick, so that histories of the same samples cut them at the same places: the first
/// chunk starts with copies of the first sample in the places of the ticks before it.
#[derive(Clone, Debug, Default)]
pub(super) struct Samples {
    full: VecDeque<Arc<[Kept]>>,
    filling: Vec<Kept>,
    /// Places of the first chunk (`full`'s, else `filling`'s) before the oldest sample kept:
    /// forgotten, or before the first sample heard.
    skipped: usize,
}

impl PartialEq for Samples {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().eq(other.iter())
    }
}

impl Samples {
    /// How many samples are kept.
    pub fn len(&self) -> usize {
        self.full.len() * CHUNK + self.filling.len() - self.skipped
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `i`, oldest first.
    ///
    /// # Panics
    /// If `i` is not below [`len`](Self::len).
    #[inline]
    pub fn get(&self, i: usize) -> &Kept {
        debug_assert!(i < self.len());
        let at = self.skipped + i;
        match self.full.get(at / CHUNK) {
            Some(c) => &c[at % CHUNK],
            None => &self.filling[at % CHUNK],
        }
    }

    pub fn front(&self) -> Option<&Kept> {
        (!self.is_empty()).then(|| self.get(0))
    }

    pub fn back(&self) -> Option<&Kept> {
        (!self.is_empty()).then(|| self.get(self.len() - 1))
    }

    /// Adds `k` after the newest sample; a chunk it completes goes to the process's table.
    pub fn push(&mut self, k: Kept) {
        if self.is_empty() {
            let before = k.sample.tick as usize % CHUNK;
            let mut filling = Vec::with_capacity(CHUNK);
            filling.resize(before, k);
            *self = Self {
                full: VecDeque::new(),
                filling,
                skipped: before,
            };
        }
        if self.filling.len() == CHUNK {
            // The chunk goes to the table (copied, or found there); its buffer fills again.
            self.full.push_back(intern(&self.filling));
            self.filling.clear();
        }
        self.filling.push(k);
    }

    /// Forgets the `n` oldest samples (all of them if `n` is more).
    pub fn forget_front(&mut self, n: usize) {
        self.skipped += n.min(self.len());
        while self.skipped >= CHUNK && !self.full.is_empty() {
            self.full.pop_front();
            self.skipped -= CHUNK;
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &Kept> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }
}

impl FromIterator<Kept> for Samples {
    fn from_iter<I: IntoIterator<Item = Kept>>(iter: I) -> Self {
        let mut out = Self::default();
        for k in iter {
            out.push(k);
        }
        out
    }
}

/// The full chunks of the process's histories, by their first and last samples' bits. A chunk
/// lives while a history holds it, but the memory of one no history holds any more stays
/// until the next sweep of the table (a `Weak` keeps its allocation): a sweep comes once the
/// entries have grown by a quarter (and 1024) since the last, so the dead stay a small part.
#[derive(Default)]
struct Table {
    chunks: HashMap<[u64; 4], Vec<Weak<[Kept]>>>,
    /// Entries (`Weak`s) now, and after the last sweep.
    entries: usize,
    swept_at: usize,
}

static TABLE: Mutex<Option<Table>> = Mutex::new(None);

/// The chunk of `samples` (a full one) kept by the process: another history's with the same
/// samples, bit for bit, or a copy of `samples`, entered in the table.
fn intern(samples: &[Kept]) -> Arc<[Kept]> {
    let (Some(a), Some(b)) = (samples.first(), samples.last()) else {
        return samples.into();
    };
    let (a, b) = (a.bits(), b.bits());
    let key = [a[0], a[6], b[1], b[6]];
    let mut table = TABLE.lock().unwrap_or_else(|e| e.into_inner());
    let table = table.get_or_insert_with(Table::default);
    let same = table.chunks.entry(key).or_default();
    if let Some(kept) = same
        .iter()
        .filter_map(Weak::upgrade)
        .find(|c| c[..] == *samples)
    {
        return kept;
    }
    let chunk: Arc<[Kept]> = samples.into();
    same.push(Arc::downgrade(&chunk));
    table.entries += 1;
    if table.entries > table.swept_at + table.swept_at / 4 + 1024 {
        let mut entries = 0;
        table.chunks.retain(|_, v| {
            v.retain(|w| w.strong_count() > 0);
            entries += v.len();
            !v.is_empty()
        });
        (table.entries, table.swept_at) = (entries, entries);
    }
    chunk
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kept(tick: u64, s: f64) -> Kept {
        Kept {
            sample: ReferenceSample {
                tick,
                x: s,
                y: 0.5 * s,
                theta: 0.1,
                v: 1.0,
                w: 0.0,
            },
            s,
        }
    }

    #[test]
    fn samples_read_back_in_order_after_pushes_and_forgetting() {
        for first in [0u64, 3, 255, 256, 700] {
            let mut s = Samples::default();
            let mut want = VecDeque::new();
            for t in first..first + 3 * CHUNK as u64 + 17 {
                s.push(kept(t, t as f64));
                want.push_back(kept(t, t as f64));
                if t % 97 == 0 {
                    let n = want.len() / 3;
                    s.forget_front(n);
                    want.drain(..n);
                }
                assert_eq!(s.len(), want.len());
                assert_eq!(s.back(), want.back());
                assert_eq!(s.front(), want.front());
            }
            assert!(s.iter().eq(want.iter()), "first tick {first}");
        }
    }

    /// Histories of random pushes (first ticks anywhere, gaps now and then), forgets of any
    /// size (all of it too), clones and restores read what a `VecDeque` of the same reads.
    #[test]
    fn any_history_reads_what_a_deque_of_the_same_samples_reads() {
        struct Rng(u64);
        impl Rng {
            /// xorshift64, then `% n`.
            fn below(&mut self, n: u64) -> u64 {
                self.0 ^= self.0 << 13;
                self.0 ^= self.0 >> 7;
                self.0 ^= self.0 << 17;
                self.0 % n
            }
        }
        let check = |s: &Samples, want: &VecDeque<Kept>| {
            assert_eq!((s.len(), s.is_empty()), (want.len(), want.is_empty()));
            assert_eq!((s.front(), s.back()), (want.front(), want.back()));
            assert!(s.iter().eq(want.iter()));
        };
        for seed in 1..200u64 {
            let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
            let mut histories: Vec<(Samples, VecDeque<Kept>, u64)> = (0..4)
                .map(|_| (Samples::default(), VecDeque::new(), rng.below(1000)))
                .collect();
            for _ in 0..1500 {
                let h = rng.below(histories.len() as u64) as usize;
                match rng.below(20) {
                    0..=13 => {
                        let gap = match rng.below(10) {
                            0 => 1 + rng.below(300),
                            _ => 1,
                        };
                        let (s, want, t) = &mut histories[h];
                        // Few distinct values: histories often hold the same chunks.
                        let k = kept(*t, (*t % 7) as f64);
                        *t += gap;
                        s.push(k);
                        want.push_back(k);
                    }
                    14..=16 => {
                        let (s, want, _) = &mut histories[h];
                        let n = rng.below(want.len() as u64 + 1) as usize;
                        s.forget_front(n);
                        want.drain(..n);
                    }
                    17 => {
                        let c = histories[h].clone();
                        histories.push(c);
                        if histories.len() > 8 {
                            histories.remove(0);
                        }
                    }
                    _ => {
                        let (s, want, _) = &mut histories[h];
                        *s = want.iter().copied().collect();
                    }
                }
                let (s, want, _) = &histories[h.min(histories.len() - 1)];
                check(s, want);
            }
            for (s, want, _) in &histories {
                check(s, want);
            }
        }
    }

    #[test]
    fn histories_of_the_same_samples_share_their_full_chunks_and_others_do_not() {
        let fill = |from: u64, to: u64, shift: f64| {
            let mut s = Samples::default();
            for t in from..to {
                s.push(kept(t, t as f64 + shift));
            }
            s
        };
        let (a, b) = (fill(1000, 2000, 0.0), fill(1000, 2000, 0.0));
        // A later start cuts at the same ticks and shares what it heard alike.
        let c = fill(1600, 2000, 0.0);
        let d = fill(1000, 2000, 1e-12);
        assert!(a.full.len() >= 3);
        for (x, y) in a.full.iter().zip(&b.full) {
            assert_eq!(x.len(), CHUNK);
            assert!(Arc::ptr_eq(x, y));
        }
        let shared = |x: &Samples, y: &Samples| {
            x.full
                .iter()
                .filter(|p| y.full.iter().any(|q| Arc::ptr_eq(p, q)))
                .count()
        };
        assert_eq!(
            shared(&a, &c),
            2,
            "the chunks of ticks 1664-1919 are full in both"
        );
        assert_eq!(shared(&a, &d), 0);
        assert!(a.iter().eq(b.iter()));
        assert!(!a.iter().eq(d.iter()));
    }
}
