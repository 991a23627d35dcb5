//! Reading the end of a run's log: its last tick, and mending the log of a plant that was
//! killed mid-write.
//!
//! The plant writes its CSV files in whole ticks, but a `kill -9` can land inside a `write(2)`
//! of a large buffer, and Linux then keeps the pages written so far: the file may end inside a
//! line, or, rarely, exactly at a line end inside a tick. [`whole_ticks`] cuts such a file back
//! to its last complete tick, so that every log a user finds parses and holds whole ticks.

use std::fs::OpenOptions;
use std::io::{self, Read as _, Seek as _, SeekFrom};
use std::path::Path;

use lockstep::log::row_ticks;

/// The most a cut can have left of one tick: 64 robots of a few hundred bytes each, with room.
const TAIL: u64 = 1 << 17;

/// What [`whole_ticks`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mended {
    /// The file already ended with a complete tick.
    Intact,
    /// The rows of tick `tick` (cut short) were removed; `bytes` in all.
    DroppedTick {
        /// The removed tick.
        tick: u64,
        /// Bytes removed.
        bytes: u64,
    },
}

/// Cuts a CSV log whose rows start with their tick (`trajectory.csv`, `adaptation.csv`) back to
/// its last complete tick. A last tick is taken as cut short when the file ends inside a line
/// or when it has fewer rows than the tick before it (a robot that left at that very tick is
/// then dropped with it: still whole ticks).
pub fn whole_ticks(path: &Path) -> io::Result<Mended> {
    let mut f = OpenOptions::new().read(true).write(true).open(path)?;
    let (len, from, tail) = read_tail(&mut f)?;
    let Some(keep) = cut_point(&tail) else {
        return Ok(Mended::Intact);
    };
    let (tick, at) = keep;
    f.set_len(from + at as u64)?;
    f.sync_all()?;
    Ok(Mended::DroppedTick {
        tick,
        bytes: len - from - at as u64,
    })
}

/// The file's length, where its tail starts, and the tail (at most [`TAIL`] bytes).
fn read_tail(f: &mut std::fs::File) -> io::Result<(u64, u64, Vec<u8>)> {
    let len = f.metadata()?.len();
    let from = len.saturating_sub(TAIL);
    f.seek(SeekFrom::Start(from))?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail)?;
    Ok((len, from, tail))
}

/// The tick of the last complete row of a log whose rows start with their tick; `None` for a
/// log without rows (or that cannot be read).
pub fn last_tick(path: &Path) -> Option<u64> {
    let (_, _, tail) = read_tail(&mut std::fs::File::open(path).ok()?).ok()?;
    row_ticks(&tail).last().map(|&(_, tick)| tick)
}

/// Where to cut `tail` (the end of a log) and the tick that goes; `None` when it ends with a
/// complete tick. The first line of the tail is skipped: it is the header, or may be cut
/// ([`row_ticks`], the logs' one reader, reads the rows).
fn cut_point(tail: &[u8]) -> Option<(u64, usize)> {
    let partial = !tail.ends_with(b"\n");
    let rows = row_ticks(tail);
    let &(_, last) = rows.last()?;
    let last_start = rows.iter().find(|(_, t)| *t == last).map(|(at, _)| *at)?;
    let in_last = rows.iter().filter(|(_, t)| *t == last).count();
    let in_previous = rows
        .iter()
        .filter(|(_, t)| last > 0 && *t == last - 1)
        .count();
    if partial || in_last < in_previous {
        Some((last, last_start))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LOG: &str = "tick,robot\n0,0\n0,1\n0,2\n1,0\n1,1\n1,2\n2,0\n2,1\n2,2\n";

    fn mend(text: &str) -> (String, Mended) {
        let dir = std::env::temp_dir().join(format!("repair-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(format!("{}.csv", text.len()));
        std::fs::write(&p, text).unwrap();
        let m = whole_ticks(&p).unwrap();
        (std::fs::read_to_string(&p).unwrap(), m)
    }

    #[test]
    fn the_last_tick_is_that_of_the_last_complete_row() {
        let dir = std::env::temp_dir().join(format!("repair-last-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("log.csv");
        for (text, want) in [
            (LOG, Some(2)),
            (&LOG[..LOG.len() - 2], Some(2)), // "2,2\n" cut to "2,": row 2,1 is the last whole
            ("tick,robot\n", None),
        ] {
            std::fs::write(&p, text).unwrap();
            assert_eq!(last_tick(&p), want, "{text:?}");
        }
    }

    #[test]
    fn a_complete_log_is_left_alone() {
        assert_eq!(mend(LOG), (LOG.to_string(), Mended::Intact));
        assert_eq!(mend("tick,robot\n").1, Mended::Intact);
    }

    #[test]
    fn a_cut_line_takes_its_tick_with_it() {
        let cut = &LOG[..LOG.len() - 3]; // "2,0\n2,1\n2" left of tick 2
        let (text, m) = mend(cut);
        assert_eq!(text, &LOG[..LOG.find("2,0").unwrap()]);
        assert_eq!(m, Mended::DroppedTick { tick: 2, bytes: 9 });
    }

    #[test]
    fn a_cut_at_a_line_end_inside_a_tick_is_found_too() {
        let cut = &LOG[..LOG.find("2,1").unwrap()]; // tick 2 has one row of three
        let (text, m) = mend(cut);
        assert_eq!(text, &LOG[..LOG.find("2,0").unwrap()]);
        assert!(matches!(m, Mended::DroppedTick { tick: 2, .. }));
    }

    #[test]
    fn a_cut_header_or_first_tick_leaves_parsable_text() {
        let (text, _) = mend("tick,robot\n0,0\n0,");
        assert_eq!(text, "tick,robot\n");
    }
}
