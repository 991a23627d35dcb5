//! Cutting a run's logs back to the last tick that every one of them holds whole: the one place
//! that mends the logs of a run cut short inside a write, whether a write failed (a full disk,
//! in `simulate` or in the plant) or the plant was killed (`kill -9`).
//!
//! The logs are written in whole ticks ([`super::RunLog`]), but each file by its own `write(2)`
//! calls: a failed or interrupted write leaves the bytes written so far (the file may end inside
//! a line, or, rarely, exactly at a line end inside a tick), and the files end at different
//! ticks. [`cut_to_common_tick`] finds the last tick that every per-tick log holds whole and cuts
//! every log, per-tick ones and event ones, back to it, so that each parses with the typed
//! reader and they all end at the same tick.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, BufRead as _, BufReader, Read as _, Seek as _, SeekFrom, Write as _};
use std::path::{Path, PathBuf};

use super::read::{line_tick, tail_rows, TailRow};

/// The logs with rows at every tick: one per robot (`trajectory.csv`, `adaptation.csv`) or one
/// per follower (`link.csv`, when kept).
pub const PER_TICK_LOGS: [&str; 3] = ["trajectory.csv", "adaptation.csv", "link.csv"];

/// The logs with rows at some ticks only (events), in tick order.
pub const EVENT_LOGS: [&str; 2] = ["membership.csv", "warnings.csv"];

/// The end of a log read to find its last whole tick: several ticks of 64 robots (a tick of 64
/// robots is about 20 KB of `trajectory.csv`).
const TAIL: u64 = 1 << 18;

/// How far [`cut_offset`] steps back at a time.
const STEP: u64 = 1 << 16;

/// The column of `trajectory.csv` that is filled for a follower (`sep_err`).
const SEP_ERR: usize = 10;

/// What [`cut_to_common_tick`] kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kept {
    /// The run's directory.
    pub dir: PathBuf,
    /// The last tick every log holds (whole); `None`: no tick (headers only).
    pub last: Option<u64>,
    /// Each log of the run found in the directory, per-tick ones first.
    pub files: Vec<KeptFile>,
}

/// One log, as [`cut_to_common_tick`] left it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeptFile {
    /// Its name (`trajectory.csv`).
    pub name: &'static str,
    /// Bytes cut off its end (0: it already ended at the common tick).
    pub removed: u64,
    /// The tick of its last complete row before the cut (`None`: header only).
    pub reached: Option<u64>,
    /// Whether it ended inside a line, and the line's tick if it can be read.
    pub ended_inside: Option<Option<u64>>,
}

impl Kept {
    /// `ticks 0 to N`, or `no tick`.
    pub fn ticks(&self) -> String {
        match self.last {
            Some(n) => format!("ticks 0 to {n}"),
            None => "no tick".to_string(),
        }
    }
}

impl fmt::Display for Kept {
    /// `log kept in out/trajectory.csv, adaptation.csv, membership.csv (ticks 0 to 69)`, then,
    /// if any was cut, `, cut back to the last tick all of them hold whole (trajectory.csv ended
    /// inside tick 70, adaptation.csv at tick 79)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.files.iter().map(|k| k.name).collect();
        let first = names.first().copied().unwrap_or("trajectory.csv");
        write!(f, "log kept in {}", self.dir.join(first).display())?;
        for n in names.iter().skip(1) {
            write!(f, ", {n}")?;
        }
        write!(f, " ({})", self.ticks())?;
        let cut: Vec<String> = self
            .files
            .iter()
            .filter(|k| k.removed > 0)
            .map(|k| match (k.ended_inside, k.reached) {
                (Some(Some(t)), _) => format!("{} ended inside tick {t}", k.name),
                (Some(None), Some(t)) => format!("{} ended inside a row after tick {t}", k.name),
                (Some(None), None) => format!("{} ended inside its first row", k.name),
                (None, Some(t)) => format!("{} reached tick {t}", k.name),
                (None, None) => format!("{} was cut", k.name),
            })
            .collect();
        if !cut.is_empty() {
            write!(
                f,
                ", cut back to the last tick all of them hold whole ({})",
                cut.join(", ")
            )?;
        }
        Ok(())
    }
}

/// One log file opened for the cut.
struct Log {
    name: &'static str,
    file: File,
    len: u64,
    /// Where the first row starts (after the header line).
    header_end: u64,
    /// The complete rows of its tail.
    rows: Vec<TailRow>,
    /// The tick of the line it ends inside, if it does: `Some(None)` when that line is cut
    /// inside its tick.
    partial: Option<Option<u64>>,
    /// Whether the tail is the whole file.
    whole_file: bool,
}

impl Log {
    fn open(dir: &Path, name: &'static str, column: usize) -> io::Result<Option<Self>> {
        let path = dir.join(name);
        let mut file = match OpenOptions::new().read(true).write(true).open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(named(&path, e)),
        };
        let len = file.metadata().map_err(|e| named(&path, e))?.len();
        let from = len.saturating_sub(TAIL);
        let tail = read_at(&mut file, from, (len - from) as usize).map_err(|e| named(&path, e))?;
        let head = read_at(&mut file, 0, 4096).map_err(|e| named(&path, e))?;
        // A file cut inside its header keeps nothing of it: it is made empty.
        let header_end = head
            .iter()
            .position(|b| *b == b'\n')
            .map_or(0, |i| i as u64 + 1);
        let partial = match tail.iter().rposition(|b| *b == b'\n') {
            _ if tail.is_empty() || tail.ends_with(b"\n") => None,
            Some(i) => Some(line_tick(&tail[i + 1..])),
            None => Some(None),
        };
        Ok(Some(Self {
            name,
            file,
            len,
            header_end,
            rows: tail_rows(&tail, column),
            partial,
            whole_file: from == 0,
        }))
    }

    /// The tick of its last complete row.
    fn last(&self) -> Option<u64> {
        self.rows.last().map(|r| r.tick)
    }

    /// Rows of `tick` in the tail.
    fn count(&self, tick: u64) -> usize {
        self.rows.iter().filter(|r| r.tick == tick).count()
    }

    /// Rows of `tick` in the tail whose cell of the tail's column is filled.
    fn filled(&self, tick: u64) -> usize {
        self.rows
            .iter()
            .filter(|r| r.tick == tick && r.filled)
            .count()
    }

    /// Whether its last tick `tick` looks whole by itself: no fewer rows than the tick before
    /// (a robot that left at that very tick makes it look cut: one whole tick is then lost).
    fn looks_whole(&self, tick: u64) -> bool {
        tick == 0 || self.count(tick) >= self.count(tick - 1)
    }
}

/// Cuts the run's logs in `dir` ([`PER_TICK_LOGS`] and [`EVENT_LOGS`], those that exist) back
/// to the last tick that every per-tick log holds whole, and returns what was kept.
///
/// A per-tick log holds every tick before its last row whole (rows are written in order); its
/// last tick is checked against the others: `trajectory.csv` and `adaptation.csv` have one row
/// per robot, `link.csv` one per follower (a `trajectory.csv` row with `sep_err`), so a log
/// that goes on past a tick gives the number of rows that tick must have. Without one, the last
/// tick must have no fewer rows than the tick before. Event logs lose their rows after the
/// common tick. A line cut short always goes. Must not run while a process still writes them.
pub fn cut_to_common_tick(dir: &Path) -> io::Result<Kept> {
    if dir.join("trajectory.parquet").is_dir() {
        return cut_parquet(dir);
    }
    let mut logs = Vec::new();
    for name in PER_TICK_LOGS {
        let column = if name == "trajectory.csv" { SEP_ERR } else { 0 };
        if let Some(l) = Log::open(dir, name, column)? {
            logs.push(l);
        }
    }
    let per_tick = logs.len();
    for name in EVENT_LOGS {
        if let Some(l) = Log::open(dir, name, 0)? {
            logs.push(l);
        }
    }
    let last = common_tick(&logs[..per_tick]);
    Ok(Kept {
        dir: dir.to_path_buf(),
        last,
        files: cut_logs(dir, logs, last)?,
    })
}

/// The per-tick logs in Parquet, by their directory names.
const PARQUET_LOGS: [&str; 3] = ["trajectory.parquet", "adaptation.parquet", "link.parquet"];

/// [`cut_to_common_tick`] of a run logged in Parquet: each per-tick log is a directory of
/// parts, each part whole and covering the same ticks in every log, so the logs keep the parts
/// all of them have (a run cut short while closing its parts may have one more in some), and
/// lose the hidden part that was being written. The CSV event logs are cut back to the last
/// tick of the kept parts.
fn cut_parquet(dir: &Path) -> io::Result<Kept> {
    let mut logs = Vec::new();
    for name in PARQUET_LOGS {
        let d = dir.join(name);
        if !d.is_dir() {
            continue;
        }
        let mut removed = 0;
        for entry in std::fs::read_dir(&d).map_err(|e| named(&d, e))? {
            let p = entry.map_err(|e| named(&d, e))?.path();
            if p.extension().is_some_and(|x| x == "tmp") {
                removed += p.metadata().map(|m| m.len()).unwrap_or(0);
                std::fs::remove_file(&p).map_err(|e| named(&p, e))?;
            }
        }
        let parts = super::parquet::parts(&d).map_err(|e| named(&d, e))?;
        logs.push((name, parts, removed));
    }
    let common = logs.iter().map(|(_, p, _)| p.len()).min().unwrap_or(0);
    let mut files = Vec::new();
    let mut last = None;
    for (name, parts, mut removed) in logs {
        let reached = parts.last().and_then(|p| super::parquet::last_tick_of(p));
        for p in &parts[common..] {
            removed += p.metadata().map(|m| m.len()).unwrap_or(0);
            std::fs::remove_file(p).map_err(|e| named(p, e))?;
        }
        if name == "trajectory.parquet" && common > 0 {
            last = super::parquet::last_tick_of(&parts[common - 1]);
        }
        files.push(KeptFile {
            name,
            removed,
            reached,
            ended_inside: None,
        });
    }
    let mut events = Vec::new();
    for name in EVENT_LOGS {
        if let Some(l) = Log::open(dir, name, 0)? {
            events.push(l);
        }
    }
    files.extend(cut_logs(dir, events, last)?);
    Ok(Kept {
        dir: dir.to_path_buf(),
        last,
        files,
    })
}

/// Cuts each CSV log of `logs` back to tick `last`.
fn cut_logs(dir: &Path, logs: Vec<Log>, last: Option<u64>) -> io::Result<Vec<KeptFile>> {
    let mut files = Vec::new();
    for mut log in logs {
        let at = cut_offset(&mut log, last).map_err(|e| named(&dir.join(log.name), e))?;
        let reached = log.last();
        if at < log.len {
            log.file
                .set_len(at)
                .and_then(|()| {
                    // Cut inside its header: the header is written anew (a few bytes of the
                    // space just freed).
                    if at == 0 {
                        log.file.seek(SeekFrom::Start(0))?;
                        writeln!(log.file, "{}", header_of(log.name))?;
                    }
                    log.file.sync_all()
                })
                .map_err(|e| named(&dir.join(log.name), e))?;
        }
        files.push(KeptFile {
            name: log.name,
            removed: log.len - at,
            reached,
            ended_inside: log.partial,
        });
    }
    Ok(files)
}

/// The last tick every per-tick log in `logs` holds whole.
fn common_tick(logs: &[Log]) -> Option<u64> {
    let by_name = |name| logs.iter().find(|l| l.name == name);
    let trajectory = by_name("trajectory.csv");
    let adaptation = by_name("adaptation.csv");
    let mut candidate: Option<Option<u64>> = None;
    for l in logs {
        let last = match l.last() {
            Some(t) => Some(t),
            // A link log without rows holds whole the ticks before the first follower's.
            None if l.name == "link.csv" => match trajectory {
                None => continue,
                Some(t) => match t.rows.iter().find(|r| r.filled) {
                    None if t.whole_file => continue,
                    Some(r) if t.whole_file => match r.tick.checked_sub(1) {
                        Some(before) => Some(before),
                        None => return None,
                    },
                    // Followers before the tail may have had rows.
                    _ => return None,
                },
            },
            None => return None,
        };
        candidate = Some(candidate.map_or(last, |c| c.min(last)));
    }
    let c = candidate.flatten()?;
    // Tick `c` in every log that ends with it: as many rows as a log that goes on past it says
    // the tick has, or else no fewer than the tick before.
    // A log that goes on past `c` and whose tail holds all of it.
    fn past(l: Option<&Log>, c: u64) -> Option<&Log> {
        l.filter(|l| {
            l.last().is_some_and(|t| t > c)
                && (l.whole_file || l.rows.first().is_some_and(|r| r.tick < c))
        })
    }
    let robots = past(trajectory, c)
        .or(past(adaptation, c))
        .map(|l| l.count(c));
    let followers = past(trajectory, c).map(|t| t.filled(c));
    let whole = logs.iter().filter(|l| l.last() == Some(c)).all(|l| {
        let want = if l.name == "link.csv" {
            followers
        } else {
            robots
        };
        match want {
            Some(n) => l.count(c) == n,
            None => {
                let agree = l.name == "link.csv"
                    || match (trajectory, adaptation) {
                        (Some(t), Some(a)) if t.last() == a.last() => t.count(c) == a.count(c),
                        _ => true,
                    };
                agree && l.looks_whole(c)
            }
        }
    });
    if whole {
        Some(c)
    } else {
        c.checked_sub(1)
    }
}

/// Where to cut `log` so that it keeps its rows of ticks up to `keep` (none for `None`): the
/// start of its first line that is cut short or of a later tick, or its end.
fn cut_offset(log: &mut Log, keep: Option<u64>) -> io::Result<u64> {
    let Some(keep) = keep else {
        return Ok(log.header_end);
    };
    // Step back until a line of a tick up to `keep` starts after the step.
    let mut start = log.len;
    let from = loop {
        start = start.saturating_sub(STEP).max(log.header_end);
        if start == log.header_end {
            break start;
        }
        let head = read_at(&mut log.file, start, 4096)?;
        let Some(nl) = head.iter().position(|b| *b == b'\n') else {
            continue;
        };
        match line_tick(&head[nl + 1..]) {
            Some(t) if t <= keep => break start + nl as u64 + 1,
            _ => continue,
        }
    };
    // Then forward, line by line.
    log.file.seek(SeekFrom::Start(from))?;
    let mut reader = BufReader::new((&log.file).take(log.len - from));
    let mut at = from;
    let mut line = Vec::new();
    loop {
        line.clear();
        let n = reader.read_until(b'\n', &mut line)?;
        if n == 0 || !line.ends_with(b"\n") {
            return Ok(at);
        }
        match line_tick(&line) {
            Some(t) if t <= keep => at += n as u64,
            _ => return Ok(at),
        }
    }
}

/// Up to `n` bytes of `f` from `at`.
fn read_at(f: &mut File, at: u64, n: usize) -> io::Result<Vec<u8>> {
    f.seek(SeekFrom::Start(at))?;
    let mut out = Vec::with_capacity(n);
    f.take(n as u64).read_to_end(&mut out)?;
    Ok(out)
}

/// The header line of the log `name`.
fn header_of(name: &str) -> &'static str {
    match name {
        "trajectory.csv" => super::TRAJECTORY_HEADER,
        "adaptation.csv" => super::ADAPTATION_HEADER,
        "link.csv" => super::LINK_HEADER,
        "membership.csv" => super::MEMBERSHIP_HEADER,
        _ => super::WARNINGS_HEADER,
    }
}

/// `e`, naming the file.
fn named(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(
        e.kind(),
        format!("cannot cut {} back to whole ticks: {e}", path.display()),
    )
}

#[cfg(test)]
mod tests {
    use super::super::{
        parse_adaptation, parse_link, parse_membership, parse_trajectory, AdaptationRow, CsvRow,
        LinkRow, MembershipEvent, MembershipRow, TrajectoryRow, ADAPTATION_HEADER, LINK_HEADER,
        MEMBERSHIP_HEADER, TRAJECTORY_HEADER,
    };
    use super::*;
    use plant::{BodyState, FormationError};

    /// A fresh directory for test `name`.
    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cut-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A row, to be written.
    type Row = Box<dyn Fn(&mut Vec<u8>)>;

    fn text(header: &str, rows: impl Iterator<Item = Row>) -> Vec<u8> {
        let mut out = format!("{header}\n").into_bytes();
        rows.for_each(|r| r(&mut out));
        out
    }

    fn row<R: CsvRow + 'static>(r: R) -> Row {
        Box::new(move |out| r.write_csv(out))
    }

    /// `trajectory.csv` of ticks `0..ticks` of robots 0 (leader), 1 and 2.
    fn trajectory(ticks: u64) -> Vec<u8> {
        text(
            TRAJECTORY_HEADER,
            (0..ticks).flat_map(|tick| {
                (0..3).map(move |robot| {
                    row(TrajectoryRow {
                        tick,
                        t: tick as f64 * 1e-3,
                        robot,
                        state: BodyState {
                            x: -1.5249753276 * robot as f64,
                            y: 0.25,
                            theta: 1.0 / 3.0,
                            v: 0.5,
                            w: 0.125,
                        },
                        u: [1.0, 2.0],
                        formation: (robot > 0).then_some(FormationError {
                            separation: 0.1,
                            bearing: 0.2,
                        }),
                        e: Some([1.0, 2.0, 3.0]),
                    })
                })
            }),
        )
    }

    fn adaptation(ticks: u64) -> Vec<u8> {
        text(
            ADAPTATION_HEADER,
            (0..ticks).flat_map(|tick| {
                (0..3).map(move |robot| {
                    row(AdaptationRow {
                        tick,
                        t: tick as f64 * 1e-3,
                        robot,
                        w1_norm: Some(0.5),
                        w2_norm: Some(0.25),
                        rho_hat: Some(1.0 / 3.0),
                    })
                })
            }),
        )
    }

    /// `link.csv` of the two followers.
    fn link(ticks: u64) -> Vec<u8> {
        text(
            LINK_HEADER,
            (0..ticks).flat_map(|tick| {
                (1..3).map(move |robot| {
                    row(LinkRow {
                        tick,
                        t: tick as f64 * 1e-3,
                        robot,
                        leader: 0,
                        sent: tick.checked_sub(1),
                    })
                })
            }),
        )
    }

    fn membership(ticks: &[u64]) -> Vec<u8> {
        let rows: Vec<_> = ticks
            .iter()
            .map(|&tick| {
                row(MembershipRow {
                    tick,
                    robot: 3,
                    event: MembershipEvent::Left,
                    slot: None,
                })
            })
            .collect();
        text(MEMBERSHIP_HEADER, rows.into_iter())
    }

    /// The bytes of `text` up to the start of tick `tick`'s row of robot `robot`.
    fn upto(text: &[u8], tick: u64, robot: u32) -> Vec<u8> {
        let s = std::str::from_utf8(text).unwrap();
        let at = s
            .find(&format!("\n{tick},{},{robot},", tick as f64 * 1e-3))
            .unwrap_or_else(|| panic!("no row {tick},{robot}"));
        text[..=at].to_vec()
    }

    fn write(d: &Path, name: &str, bytes: &[u8]) {
        std::fs::write(d.join(name), bytes).unwrap();
    }

    fn read(d: &Path, name: &str) -> String {
        std::fs::read_to_string(d.join(name)).unwrap()
    }

    /// Every log parses with the typed reader and ends at tick `last` (or has no row).
    fn assert_all_end_at(d: &Path, last: Option<u64>) {
        let t = parse_trajectory(&read(d, "trajectory.csv")).unwrap();
        let a = parse_adaptation(&read(d, "adaptation.csv")).unwrap();
        assert_eq!(t.last().map(|r| r.tick), last);
        assert_eq!(a.last().map(|r| r.tick), last);
        assert_eq!(t.len(), a.len());
        assert_eq!(t.len() as u64, last.map_or(0, |l| 3 * (l + 1)));
        if d.join("link.csv").exists() {
            let l = parse_link(&read(d, "link.csv")).unwrap();
            assert_eq!(l.len() as u64, last.map_or(0, |l| 2 * (l + 1)));
        }
        if d.join("membership.csv").exists() {
            let m = parse_membership(&read(d, "membership.csv")).unwrap();
            assert!(m.iter().all(|r| Some(r.tick) <= last), "{m:?}");
        }
    }

    #[test]
    fn logs_that_end_at_one_whole_tick_are_left_alone() {
        let d = dir("alone");
        write(&d, "trajectory.csv", &trajectory(80));
        write(&d, "adaptation.csv", &adaptation(80));
        write(&d, "membership.csv", &membership(&[5]));
        let kept = cut_to_common_tick(&d).unwrap();
        assert_eq!(kept.last, Some(79));
        assert!(kept.files.iter().all(|f| f.removed == 0), "{kept:?}");
        assert_eq!(
            kept.to_string(),
            format!(
                "log kept in {}, adaptation.csv, membership.csv (ticks 0 to 79)",
                d.join("trajectory.csv").display()
            )
        );
        assert_all_end_at(&d, Some(79));
    }

    #[test]
    fn a_row_cut_short_takes_every_log_back_to_the_tick_before() {
        // The full disk of issue 19: trajectory.csv ends inside a row of tick 70, adaptation.csv
        // goes on to tick 79 (also cut inside a row), membership.csv names tick 75.
        let d = dir("full");
        let mut t = upto(&trajectory(100), 70, 2);
        t.extend_from_slice(b"70,0.07,2,-1.5249753276");
        let mut a = upto(&adaptation(100), 79, 1);
        a.extend_from_slice(b"79,0.079,1,0.5,0.2");
        write(&d, "trajectory.csv", &t);
        write(&d, "adaptation.csv", &a);
        write(&d, "membership.csv", &membership(&[5, 69, 70, 75]));
        let kept = cut_to_common_tick(&d).unwrap();
        assert_eq!(kept.last, Some(69));
        assert_all_end_at(&d, Some(69));
        assert_eq!(
            parse_membership(&read(&d, "membership.csv")).unwrap().len(),
            2
        );
        assert_eq!(
            kept.to_string(),
            format!(
                "log kept in {}, adaptation.csv, membership.csv (ticks 0 to 69), cut back to the \
                 last tick all of them hold whole (trajectory.csv ended inside tick 70, \
                 adaptation.csv ended inside tick 79, membership.csv reached tick 75)",
                d.join("trajectory.csv").display()
            )
        );
        // Once cut, cutting again changes nothing.
        let again = cut_to_common_tick(&d).unwrap();
        assert_eq!(again.last, Some(69));
        assert!(again.files.iter().all(|f| f.removed == 0));
    }

    #[test]
    fn a_cut_at_a_line_end_inside_a_tick_is_found_by_the_other_logs() {
        let d = dir("line-end");
        // Tick 70 of trajectory.csv has robots 0 and 1, and the file ends at a line end.
        write(&d, "trajectory.csv", &upto(&trajectory(100), 70, 2));
        write(&d, "adaptation.csv", &adaptation(75));
        assert_eq!(cut_to_common_tick(&d).unwrap().last, Some(69));
        assert_all_end_at(&d, Some(69));

        // Both end with the same tick, one of them a row short.
        let d = dir("line-end-both");
        write(&d, "trajectory.csv", &trajectory(71));
        write(&d, "adaptation.csv", &upto(&adaptation(100), 70, 2));
        assert_eq!(cut_to_common_tick(&d).unwrap().last, Some(69));
        assert_all_end_at(&d, Some(69));

        // Or both short of their tick by as many rows: fewer than the tick before.
        let d = dir("line-end-same");
        write(&d, "trajectory.csv", &upto(&trajectory(100), 70, 2));
        write(&d, "adaptation.csv", &upto(&adaptation(100), 70, 2));
        assert_eq!(cut_to_common_tick(&d).unwrap().last, Some(69));
        assert_all_end_at(&d, Some(69));
    }

    #[test]
    fn a_link_log_counts_its_followers_and_one_without_rows_holds_no_tick_of_theirs() {
        let d = dir("link");
        write(&d, "trajectory.csv", &trajectory(90));
        write(&d, "adaptation.csv", &adaptation(90));
        // Tick 60 has follower 1's row only, at a line end.
        let l = link(90);
        let s = std::str::from_utf8(&l).unwrap();
        let at = s.find("\n60,0.06,2,").unwrap();
        write(&d, "link.csv", &l[..=at]);
        assert_eq!(cut_to_common_tick(&d).unwrap().last, Some(59));
        assert_all_end_at(&d, Some(59));

        // A link log still header only, while the trajectory has followers from tick 0.
        let d = dir("link-empty");
        write(&d, "trajectory.csv", &trajectory(90));
        write(&d, "adaptation.csv", &adaptation(90));
        write(&d, "link.csv", &link(0));
        let kept = cut_to_common_tick(&d).unwrap();
        assert_eq!(kept.last, None);
        assert_all_end_at(&d, None);
        assert!(kept.to_string().contains("(no tick)"), "{kept}");
    }

    #[test]
    fn logs_far_apart_are_cut_far_back() {
        // Much more than the tail read apart: the cut steps back through the file.
        let d = dir("far");
        write(&d, "trajectory.csv", &trajectory(9000));
        write(&d, "adaptation.csv", &adaptation(1234));
        let kept = cut_to_common_tick(&d).unwrap();
        assert_eq!(kept.last, Some(1233));
        assert_all_end_at(&d, Some(1233));
    }

    #[test]
    fn a_log_cut_inside_its_header_or_first_row_keeps_no_tick_and_its_header() {
        let d = dir("header");
        write(&d, "trajectory.csv", &trajectory(10)[..20]);
        write(&d, "adaptation.csv", &adaptation(10));
        let kept = cut_to_common_tick(&d).unwrap();
        assert_eq!(kept.last, None);
        assert_all_end_at(&d, None);
        assert_eq!(read(&d, "trajectory.csv"), format!("{TRAJECTORY_HEADER}\n"));

        let d = dir("first-row");
        let mut t = trajectory(0);
        t.extend_from_slice(b"0,0,0,-1");
        write(&d, "trajectory.csv", &t);
        write(&d, "adaptation.csv", &adaptation(3));
        assert_eq!(cut_to_common_tick(&d).unwrap().last, None);
        assert_all_end_at(&d, None);
    }
}
