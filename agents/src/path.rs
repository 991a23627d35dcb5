//! The formation root's reference path as a follower of the trail law keeps it (issue 16): the
//! samples relayed down the tree, their arc length, and the slot a robot keeps along them.
//!
//! Between two samples the reference moves on the exact arc of the first sample's `v_r, w_r`
//! (docs/model.md §2), so a point at any arc length is found exactly by moving the sample before
//! it along that arc. Before the oldest sample kept the path is the straight line behind it
//! along its heading (the formation's straight line before the start); after the newest it is
//! the newest sample's arc continued (what a follower does while relayed samples are in flight).

use std::cell::Cell;

mod samples;

use samples::{Kept, Samples};

use crate::controller::ReferenceSample;
use crate::reference::ReferencePose;

/// Where a robot's slot sits relative to the root's reference path: `behind` m of arc length
/// behind the root's point and `lateral` m to its left (negative: right), a lane parallel to
/// the path.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrailOffset {
    /// Arc length `S` behind the root's reference point, in m.
    pub behind: f64,
    /// Lateral offset `Y` to the left of the path, in m.
    pub lateral: f64,
}

impl TrailOffset {
    /// The offset of a follower whose leader has offset `self`, keeping separation `l_d` (m) and
    /// bearing `psi_d` (rad) in the straight-line formation: `S += d - l_d cos(psi_d)`,
    /// `Y += l_d sin(psi_d)` (its axle `c_j = c_i + l_d e(theta + psi_d) - d e(theta)`,
    /// docs/model.md §1, with every heading equal).
    pub fn then(self, separation_d: f64, bearing_d: f64, d: f64) -> Self {
        Self {
            behind: self.behind + d - separation_d * bearing_d.cos(),
            lateral: self.lateral + separation_d * bearing_d.sin(),
        }
    }
}

/// A point of the slot trajectory: the pose and the velocities the slot moves with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlotPoint {
    /// The slot's pose (its axle midpoint and heading), in m and rad.
    pub pose: ReferencePose,
    /// The slot's linear velocity `v_s = v_r (1 - Y kappa)`, in m/s.
    pub v: f64,
    /// The slot's angular velocity `w_s = v_r kappa`, in rad/s.
    pub w: f64,
    /// The speed `v_r` of the root's point along the path (the arc length's rate), in m/s.
    pub v_path: f64,
    /// The arc length along the root's path of the slot's point, in m (what the history must
    /// still hold).
    pub arc: f64,
}

/// The root's reference path as heard: the samples a slot still needs, oldest first (kept in
/// chunks shared by the histories of the process that heard the same: `path/samples.rs`).
#[derive(Clone, Debug)]
pub struct PathHistory {
    h: f64,
    kept: Samples,
    /// The two latest lookups of [`point`](Self::point): arc length and the index found. A
    /// robot looks up the same few arc lengths tick after tick (its slot, its leader's), each
    /// a sample or so further on, so a search that starts from the nearer one takes a few steps
    /// where a binary search over the whole history took its length's logarithm in cache
    /// misses (a quarter of a 10,000-robot tick). Either search finds the one index where the
    /// arc lengths pass `sigma`, so the results are the same bits.
    recent: Cell<[(f64, usize); 2]>,
}

/// Histories are equal when they hold the same samples; where their searches start is not
/// part of what they are.
impl PartialEq for PathHistory {
    fn eq(&self, other: &Self) -> bool {
        self.h == other.h && self.kept == other.kept
    }
}

/// Newton steps at most per link of [`PathHistory::slot_along_lanes`] (it converges in 2-3).
const NEWTON_STEPS: usize = 8;

/// Numbers per kept sample in [`PathHistory::save`].
const SAVED_PER_SAMPLE: usize = 7;

impl PathHistory {
    /// An empty history for step `h` (s).
    pub fn new(h: f64) -> Self {
        Self {
            h,
            kept: Samples::default(),
            recent: Cell::new([(0.0, 0); 2]),
        }
    }

    /// Whether no sample has been heard.
    pub fn is_empty(&self) -> bool {
        self.kept.is_empty()
    }

    /// How many samples are kept.
    pub fn len(&self) -> usize {
        self.kept.len()
    }

    /// Adds a sample heard; one not newer than the newest kept (a relayed share heard again) is
    /// ignored. Its arc length is the previous sample's plus `|v_r| h` per tick between them
    /// (exact when no sample was lost in between, docs/model.md §2).
    pub fn push(&mut self, sample: ReferenceSample) {
        let s = match self.kept.back() {
            Some(last) if sample.tick <= last.sample.tick => return,
            Some(last) => {
                last.s + last.sample.v.abs() * (sample.tick - last.sample.tick) as f64 * self.h
            }
            None => 0.0,
        };
        self.kept.push(Kept { sample, s });
    }

    /// The arc length of the root's reference point at tick `tick`, extrapolated from the
    /// newest sample with its speed; `None` before any sample.
    pub fn arc_at(&self, tick: u64) -> Option<f64> {
        let last = self.kept.back()?;
        let ticks = tick.saturating_sub(last.sample.tick) as f64;
        Some(last.s + last.sample.v.abs() * ticks * self.h)
    }

    /// The root's current speed `v_r` as heard (the newest sample's); `None` before any sample.
    pub fn speed(&self) -> Option<f64> {
        self.kept.back().map(|k| k.sample.v)
    }

    /// The path's pose at arc length `sigma` and its curvature `kappa` there (1/m).
    ///
    /// # Panics
    /// If no sample has been heard.
    pub fn point(&self, sigma: f64) -> (ReferencePose, f64) {
        let first = self.kept.front().expect("a sample heard");
        // The last sample at or before sigma, or the straight line behind the oldest.
        let i = self.partition(sigma);
        let (base, kappa) = match i {
            0 => (first, 0.0),
            _ => {
                let k = self.kept.get(i - 1);
                let kappa = if k.sample.v == 0.0 {
                    0.0
                } else {
                    k.sample.w / k.sample.v.abs()
                };
                (k, kappa)
            }
        };
        let q = ReferencePose {
            x: base.sample.x,
            y: base.sample.y,
            theta: base.sample.theta,
        };
        (along_arc(q, kappa, sigma - base.s), kappa)
    }

    /// The index of the first kept sample beyond arc length `sigma` (the kept arc lengths never
    /// decrease): what `self.kept.partition_point(|k| k.s <= sigma)` returns, found by galloping
    /// from the nearer of the two latest lookups and then bisecting.
    fn partition(&self, sigma: f64) -> usize {
        let n = self.kept.len();
        let at_or_before = |j: usize| self.kept.get(j).s <= sigma;
        let mut recent = self.recent.get();
        let nearer = usize::from((recent[1].0 - sigma).abs() < (recent[0].0 - sigma).abs());
        let from = recent[nearer].1.min(n);
        // The index lies in lo..=hi.
        let (mut lo, mut hi);
        if from < n && at_or_before(from) {
            (lo, hi) = (from + 1, n);
            let mut step = 1;
            while from + step < n {
                if !at_or_before(from + step) {
                    hi = from + step;
                    break;
                }
                lo = from + step + 1;
                step *= 2;
            }
        } else {
            (lo, hi) = (0, from);
            let mut step = 1;
            while step <= from {
                if at_or_before(from - step) {
                    lo = from - step + 1;
                    break;
                }
                hi = from - step;
                step *= 2;
            }
        }
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if at_or_before(mid) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        recent[nearer] = (sigma, lo);
        self.recent.set(recent);
        lo
    }

    /// The slot `offset` behind the root at tick `tick`: the path's point at arc length
    /// `s_r(t_k) - S`, moved `Y` to its left; `None` before any sample.
    pub fn slot(&self, tick: u64, offset: TrailOffset) -> Option<SlotPoint> {
        let v_r = self.speed()?;
        let sigma = self.arc_at(tick)? - offset.behind;
        let (q, kappa) = self.point(sigma);
        let (sin, cos) = q.theta.sin_cos();
        Some(SlotPoint {
            pose: ReferencePose {
                x: q.x - offset.lateral * sin,
                y: q.y + offset.lateral * cos,
                theta: q.theta,
            },
            v: v_r * (1.0 - offset.lateral * kappa),
            w: v_r.abs() * kappa,
            v_path: v_r,
            arc: sigma,
        })
    }

    /// The slot at tick `tick` of a robot whose links from the root are `chain` (each link's
    /// `S` and `Y` increments in the straight-line formation), with each link's spacing measured
    /// along its leader's own lane rather than along the root's path (the variant of issue 16).
    ///
    /// Along a lane `Y` beside the path the arc length is `ds (1 - Y kappa)`, so between root
    /// arc lengths `a < b` it is `(b - a) - Y (theta(b) - theta(a))`. Link `m` puts its robot at
    /// the root arc `a` where that lane length behind its leader's `b` equals the link's `S`
    /// (solved by Newton's method), on the lane `Y_m = Y_(m-1) + dY`. The point moves at
    /// `a' = b' (1 - Y kappa(b)) / (1 - Y kappa(a))`. `None` before any sample.
    pub fn slot_along_lanes(&self, tick: u64, chain: &[TrailOffset]) -> Option<SlotPoint> {
        let v_r = self.speed()?;
        let (mut b, mut rate, mut lane) = (self.arc_at(tick)?, v_r.abs(), 0.0);
        for link in chain {
            let (at_b, kappa_b) = self.point(b);
            let mut a = b - link.behind;
            for _ in 0..NEWTON_STEPS {
                let (at_a, kappa_a) = self.point(a);
                let f = (b - a) - lane * (at_b.theta - at_a.theta) - link.behind;
                let slope = -1.0 + lane * kappa_a;
                if f.abs() < 1e-12 || slope == 0.0 {
                    break;
                }
                a -= f / slope;
            }
            let (_, kappa_a) = self.point(a);
            let den = 1.0 - lane * kappa_a;
            if den != 0.0 {
                rate *= (1.0 - lane * kappa_b) / den;
            }
            b = a;
            lane += link.lateral;
        }
        let (q, kappa) = self.point(b);
        let (sin, cos) = q.theta.sin_cos();
        Some(SlotPoint {
            pose: ReferencePose {
                x: q.x - lane * sin,
                y: q.y + lane * cos,
                theta: q.theta,
            },
            v: rate * (1.0 - lane * kappa),
            w: rate * kappa,
            v_path: v_r,
            arc: b,
        })
    }

    /// Forgets the samples no slot at arc length `sigma` or later needs (keeping the one at or
    /// before it).
    pub fn forget_before(&mut self, sigma: f64) {
        let mut forgotten = 0;
        while self.kept.len() >= forgotten + 2 && self.kept.get(forgotten + 1).s <= sigma {
            forgotten += 1;
        }
        self.kept.forget_front(forgotten);
        let recent = self.recent.get_mut();
        for (_, i) in recent.iter_mut() {
            *i = i.saturating_sub(forgotten);
        }
    }

    /// The kept samples as flat numbers: `tick, x, y, theta, v, w, s` each.
    pub fn save(&self, out: &mut Vec<f64>) {
        out.push(self.kept.len() as f64);
        for k in self.kept.iter() {
            let m = &k.sample;
            out.extend([m.tick as f64, m.x, m.y, m.theta, m.v, m.w, k.s]);
        }
    }

    /// Restores from `state` what [`save`](Self::save) wrote at its start; returns how many
    /// numbers it used, or `None` if `state` is too short.
    pub fn restore(&mut self, state: &[f64]) -> Option<usize> {
        let n = *state.first()? as usize;
        let used = 1 + n * SAVED_PER_SAMPLE;
        let numbers = state.get(1..used)?;
        self.kept = numbers
            .chunks_exact(SAVED_PER_SAMPLE)
            .map(|c| Kept {
                sample: ReferenceSample {
                    tick: c[0] as u64,
                    x: c[1],
                    y: c[2],
                    theta: c[3],
                    v: c[4],
                    w: c[5],
                },
                s: c[6],
            })
            .collect();
        self.recent.set([(0.0, 0); 2]);
        Some(used)
    }
}

/// The pose `q` moved `ds` m (negative: backwards) along the arc of curvature `kappa`.
fn along_arc(q: ReferencePose, kappa: f64, ds: f64) -> ReferencePose {
    if kappa == 0.0 {
        let (sin, cos) = q.theta.sin_cos();
        return ReferencePose {
            x: q.x + ds * cos,
            y: q.y + ds * sin,
            theta: q.theta,
        };
    }
    let theta = q.theta + kappa * ds;
    ReferencePose {
        x: q.x + (theta.sin() - q.theta.sin()) / kappa,
        y: q.y - (theta.cos() - q.theta.cos()) / kappa,
        theta,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Piece, ReferenceSpec};

    fn s_curve() -> ReferenceSpec {
        let p = |value, until| Piece {
            value,
            until,
            inclusive: until.is_some(),
        };
        ReferenceSpec::TurnRate {
            speed: vec![p(5.0, None)],
            turn_rate: vec![p(0.5, Some(10.0)), p(-0.5, None)],
        }
    }

    /// The samples of `spec` for ticks `0..n`.
    fn samples(spec: &ReferenceSpec, n: u64, h: f64) -> Vec<ReferenceSample> {
        let mut q = spec.start();
        (0..n)
            .map(|k| {
                let t = k as f64 * h;
                let (v, w) = spec.velocity(t);
                let s = ReferenceSample {
                    tick: k,
                    x: q.x,
                    y: q.y,
                    theta: q.theta,
                    v,
                    w,
                };
                q = spec.advance(q, t, (k + 1) as f64 * h, h);
                s
            })
            .collect()
    }

    #[test]
    fn offsets_compose_link_by_link() {
        let d = 0.25;
        let column = TrailOffset::default().then(2.0, std::f64::consts::PI, d);
        assert!((column.behind - 2.25).abs() < 1e-15 && column.lateral.abs() < 1e-15);
        let left = TrailOffset::default().then(2.0, 120f64.to_radians(), d);
        let right = left.then(2.0, (-120f64).to_radians(), d);
        assert!((left.behind - 1.25).abs() < 1e-12, "{left:?}");
        assert!((left.lateral - 3f64.sqrt()).abs() < 1e-12);
        assert!((right.behind - 2.5).abs() < 1e-12 && right.lateral.abs() < 1e-12);
    }

    /// A point between samples equals the reference's own sample at that arc length, and a
    /// lost sample in between changes nothing while the turn rate holds.
    #[test]
    fn a_point_of_the_path_is_the_reference_at_that_arc_length() {
        let h = 0.001;
        let spec = s_curve();
        let all = samples(&spec, 12_000, h);
        let mut history = PathHistory::new(h);
        for s in all.iter().filter(|s| s.tick % 7 != 3) {
            history.push(*s);
        }
        for k in [0u64, 1, 500, 4_321, 9_999, 10_001, 11_998] {
            let (q, _) = history.point(5.0 * k as f64 * h);
            let want = all[k as usize];
            let err = (q.x - want.x).hypot(q.y - want.y);
            assert!(err < 1e-9, "tick {k}: {err}");
            assert!((q.theta - want.theta).abs() < 1e-9, "tick {k}");
        }
        // Behind the first sample: the straight line along its heading.
        let (q, kappa) = history.point(-3.0);
        assert_eq!((q.x, q.y, q.theta, kappa), (-3.0, 0.0, 0.0, 0.0));
    }

    #[test]
    fn a_slot_moves_on_its_lane_and_extrapolates_past_the_newest_sample() {
        let h = 0.001;
        let spec = s_curve();
        let all = samples(&spec, 3_000, h);
        let mut history = PathHistory::new(h);
        for s in &all[..2_000] {
            history.push(*s);
        }
        // 1000 ticks after the newest sample: on the continued arc, 5 m further.
        let ahead = history.slot(2_999, TrailOffset::default()).unwrap();
        let want = all[2_999];
        assert!((ahead.pose.x - want.x).hypot(ahead.pose.y - want.y) < 1e-9);
        // A lane 2 m to the left of a left turn of radius 10 m: radius 8, speed 4.
        let lane = TrailOffset {
            behind: 5.0,
            lateral: 2.0,
        };
        let slot = history.slot(1_999, lane).unwrap();
        let centre = (0.0, 10.0);
        let r = (slot.pose.x - centre.0).hypot(slot.pose.y - centre.1);
        assert!((r - 8.0).abs() < 1e-9, "radius {r}");
        assert!((slot.v - 4.0).abs() < 1e-12 && (slot.w - 0.5).abs() < 1e-12);
        // Forgetting keeps what the slot needs.
        let before = history.slot(1_999, lane);
        history.forget_before(5.0 * 1.999 - 5.0);
        assert!(history.len() < 2_000);
        assert_eq!(history.slot(1_999, lane), before);
    }

    /// Along lanes: on a straight path, or with every lane 0 (a column), the variant is the
    /// root-path slot; in a turn, a link beside the path measures its spacing along its
    /// leader's lane, which is shorter on the inside.
    #[test]
    fn spacing_along_the_leaders_lane_is_the_root_spacing_on_lane_zero() {
        let h = 0.001;
        let all = samples(&s_curve(), 3_000, h);
        let mut history = PathHistory::new(h);
        for s in &all {
            history.push(*s);
        }
        let column = [TrailOffset {
            behind: 2.25,
            lateral: 0.0,
        }; 3];
        let sum = TrailOffset {
            behind: 6.75,
            lateral: 0.0,
        };
        let (a, b) = (
            history.slot_along_lanes(2_999, &column).unwrap(),
            history.slot(2_999, sum).unwrap(),
        );
        assert!((a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y) < 1e-9);
        assert!((a.v - b.v).abs() < 1e-9 && (a.w - b.w).abs() < 1e-12);
        // A link 2 m to the left of a left turn of radius 10, then 1 m behind along that lane
        // (radius 8): 1 m of lane is 1.25 m of the root's path.
        let tree = [
            TrailOffset {
                behind: 0.0,
                lateral: 2.0,
            },
            TrailOffset {
                behind: 1.0,
                lateral: 0.0,
            },
        ];
        let lane = history.slot_along_lanes(2_999, &tree).unwrap();
        let root = history.arc_at(2_999).unwrap();
        assert!((root - lane.arc - 1.25).abs() < 1e-9, "{}", root - lane.arc);
        assert!((lane.v - 4.0).abs() < 1e-9, "{}", lane.v);
    }

    /// The search from the latest lookups finds `partition_point`'s index for any arc length,
    /// in any order, before and after samples are forgotten (arc lengths repeat where the
    /// reference stands still).
    #[test]
    fn a_lookup_finds_the_index_of_a_binary_search_from_anywhere() {
        let h = 0.001;
        let mut all = samples(&s_curve(), 400, h);
        for s in &mut all[100..140] {
            s.v = 0.0;
        }
        let mut p = PathHistory::new(h);
        for s in &all {
            p.push(*s);
        }
        let end = p.arc_at(400).unwrap();
        // SplitMix64: arc lengths from before the oldest to past the newest.
        let mut state = 7_u64;
        let mut next = || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            (z ^ (z >> 31)) as f64 / u64::MAX as f64
        };
        for round in 0..3 {
            let kept: Vec<f64> = p.kept.iter().map(|k| k.s).collect();
            let mut sigmas: Vec<f64> = (0..500).map(|_| -0.1 + next() * (end + 0.2)).collect();
            sigmas.extend(kept.iter().copied());
            sigmas.extend((0..200).map(|i| kept[0] + i as f64 * h * 0.3));
            for sigma in sigmas {
                let want = p.kept.iter().take_while(|k| k.s <= sigma).count();
                assert_eq!(p.partition(sigma), want, "round {round}, sigma {sigma}");
            }
            p.forget_before(kept[kept.len() / 3]);
        }
    }

    #[test]
    fn a_saved_history_restores_exactly_and_a_repeated_sample_is_ignored() {
        let h = 0.001;
        let all = samples(&s_curve(), 100, h);
        let mut a = PathHistory::new(h);
        for s in &all {
            a.push(*s);
            a.push(*s);
        }
        assert_eq!(a.len(), 100);
        let mut out = vec![];
        a.save(&mut out);
        out.push(42.0);
        let mut b = PathHistory::new(h);
        assert_eq!(b.restore(&out), Some(out.len() - 1));
        assert_eq!(a, b);
        assert_eq!(b.restore(&out[..10]), None);
    }
}
