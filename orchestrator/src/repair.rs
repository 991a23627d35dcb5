//! What a run that failed or was interrupted leaves: its logs cut back to the last tick that all
//! of them hold whole, and the words that say so.
//!
//! The logs are written in whole ticks, but a write that fails (a full disk) or a plant killed
//! inside a `write(2)` leaves the bytes written so far, and each file ends at its own tick.
//! [`keep_whole_ticks`] runs the logs' one cut ([`lockstep::log::cut_to_common_tick`]) once no
//! process writes them any more, for `simulate` and for `spawn` alike.

use std::path::Path;

use lockstep::log::{cut_to_common_tick, row_ticks};

/// The most a log's tail read by [`last_tick`] holds: a few ticks of 64 robots.
const TAIL: u64 = 1 << 17;

/// Cuts the logs of the run in `dir` back to the last tick all of them hold whole and says
/// what they hold: `log kept in out/trajectory.csv, adaptation.csv, membership.csv (ticks 0 to
/// 69)`, and which were cut. Only once every process writing them has stopped.
pub fn keep_whole_ticks(dir: &Path) -> String {
    match cut_to_common_tick(dir) {
        Ok(kept) => kept.to_string(),
        Err(e) => format!("{}; {e}", as_it_is(dir)),
    }
}

/// What the logs of `dir` hold, read only, for logs another process may still write (a plant
/// started by hand): `log kept in out/trajectory.csv (ticks 0 to N)`.
pub fn as_it_is(dir: &Path) -> String {
    let log = lockstep::log::log_path(dir, "trajectory");
    let last = if log.is_dir() {
        // The parts written so far (the one under way is hidden until whole).
        lockstep::log::parquet::parts(&log).ok().and_then(|p| {
            p.last()
                .and_then(|p| lockstep::log::parquet::last_tick_of(p))
        })
    } else {
        last_tick(&log)
    };
    format!(
        "log kept in {} ({})",
        log.display(),
        crate::summary::logged_ticks(last)
    )
}

/// The tick of the last complete row of a log whose rows start with their tick; `None` for a
/// log without rows (or that cannot be read).
pub fn last_tick(path: &Path) -> Option<u64> {
    use std::io::{Read as _, Seek as _, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(TAIL))).ok()?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail).ok()?;
    row_ticks(&tail).last().map(|&(_, tick)| tick)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_tick_is_that_of_the_last_complete_row() {
        const LOG: &str = "tick,robot\n0,0\n0,1\n0,2\n1,0\n1,1\n1,2\n2,0\n2,1\n2,2\n";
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
}
