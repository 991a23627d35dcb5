//! The run's logs: `trajectory.csv` of SPEC section 8 (one CSV row per tick and robot),
//! `adaptation.csv`, `link.csv` and `membership.csv`, written in whole ticks; and their one
//! typed reader ([`read`]).

mod cut;
mod read;

pub use cut::{cut_to_common_tick, Kept, KeptFile, EVENT_LOGS, PER_TICK_LOGS};

pub use read::{
    parse_adaptation, parse_link, parse_membership, parse_trajectory, row_ticks, ParseError,
};

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use plant::BodyState;
use plant::FormationError;

/// The header line of `trajectory.csv` (SPEC section 8), without the newline.
pub const TRAJECTORY_HEADER: &str =
    "tick,t,robot,x,y,theta,v,omega,u_r,u_l,sep_err,bearing_err,e1,e2,e3";

/// One row of `trajectory.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k = k h`, in s.
    pub t: f64,
    /// Robot id.
    pub robot: u32,
    /// Body state at `t_k` (axle midpoint, `theta` unwrapped).
    pub state: BodyState,
    /// `u_k = [u_r; u_l]`, in V.
    pub u: [f64; 2],
    /// Formation error for a follower; empty cells for a robot without a leader.
    pub formation: Option<FormationError>,
    /// The robot's own controller errors `e1, e2, e3` (SPEC sections 3 and 4); empty cells
    /// for a law that reports none.
    pub e: Option<[f64; 3]>,
}

impl TrajectoryRow {
    /// Appends the row and its newline to `out`, every number in shortest round-trip form
    /// (Rust's `Display` for `f64`: the fewest digits that read back to the same bits).
    pub fn write_csv(&self, out: &mut Vec<u8>) {
        let s = &self.state;
        // Writing into a Vec cannot fail.
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{},{},",
            self.tick, self.t, self.robot, s.x, s.y, s.theta, s.v, s.w, self.u[0], self.u[1]
        );
        let _ = match self.formation {
            Some(f) => write!(out, "{},{},", f.separation, f.bearing),
            None => write!(out, ",,"),
        };
        let _ = match self.e {
            Some(e) => writeln!(out, "{},{},{}", e[0], e[1], e[2]),
            None => writeln!(out, ",,"),
        };
    }
}

/// A row of one of the run's CSV files.
pub trait CsvRow {
    /// Appends the row and its newline to `out`.
    fn write_csv(&self, out: &mut Vec<u8>);
    /// The tick the row belongs to.
    fn tick(&self) -> u64;
}

impl CsvRow for TrajectoryRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        TrajectoryRow::write_csv(self, out)
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `adaptation.csv`, without the newline.
pub const ADAPTATION_HEADER: &str = "tick,t,robot,w1_norm,w2_norm,rho_hat";

/// One row of `adaptation.csv`: a robot's adaptive estimates after tick `k` (SPEC section 5),
/// for the plots (not part of SPEC's log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptationRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// Robot id.
    pub robot: u32,
    /// `|W1_hat|_2`; empty for a law without adaptation.
    pub w1_norm: Option<f64>,
    /// `|W2_hat|_2`; empty for a law without adaptation.
    pub w2_norm: Option<f64>,
    /// `rho_hat`; empty for a law without adaptation.
    pub rho_hat: Option<f64>,
}

/// A number, or an empty cell.
struct Cell(Option<f64>);

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(v) => write!(f, "{v}"),
            None => Ok(()),
        }
    }
}

impl CsvRow for AdaptationRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{}",
            self.tick,
            self.t,
            self.robot,
            Cell(self.w1_norm),
            Cell(self.w2_norm),
            Cell(self.rho_hat)
        );
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `link.csv`, without the newline.
pub const LINK_HEADER: &str = "tick,t,robot,leader,sent_tick,age_ticks";

/// One row of `link.csv`, written when the leader-follower link is delayed or lossy: which of
/// its leader's shares a follower acted on at tick `k` (not part of SPEC's log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// The follower.
    pub robot: u32,
    /// Its leader at tick `k`.
    pub leader: u32,
    /// The tick the share it used was sent at; `None` (empty cells) when it had heard none.
    pub sent: Option<u64>,
}

impl CsvRow for LinkRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = match self.sent {
            Some(s) => writeln!(
                out,
                "{},{},{},{},{},{}",
                self.tick,
                self.t,
                self.robot,
                self.leader,
                s,
                self.tick.saturating_sub(s)
            ),
            None => writeln!(
                out,
                "{},{},{},{},,",
                self.tick, self.t, self.robot, self.leader
            ),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `warnings.csv`, without the newline.
pub const WARNINGS_HEADER: &str = "tick,t,robot,leader,warning,separation_m";

/// What an [`WarningRow`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WarningKind {
    /// From this tick on the robot's law warns that the separation it senses differs from its
    /// slot's by more than the scenario's threshold (the trail law: a stalled or lost leader).
    SeparationMismatch,
    /// From this tick on it no longer warns.
    SeparationMismatchEnd,
}

impl WarningKind {
    /// Its name in `warnings.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::SeparationMismatch => "separation-mismatch",
            Self::SeparationMismatchEnd => "separation-mismatch-end",
        }
    }
}

/// One row of `warnings.csv`: a warning of a robot's law beginning or ending at tick `k` (not
/// part of SPEC's log; one row per change, not per tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarningRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// The robot.
    pub robot: u32,
    /// Its leader at tick `k`, if it senses one.
    pub leader: Option<u32>,
    /// What happened.
    pub event: WarningKind,
    /// The separation `l_ij` it senses at tick `k`, in m; empty without a leader.
    pub separation: Option<f64>,
}

impl CsvRow for WarningRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = write!(out, "{},{},{},", self.tick, self.t, self.robot);
        let _ = match self.leader {
            Some(l) => write!(out, "{l},"),
            None => write!(out, ","),
        };
        let _ = match self.separation {
            Some(l) => writeln!(out, "{},{l}", self.event.name()),
            None => writeln!(out, "{},", self.event.name()),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `membership.csv`, without the newline.
pub const MEMBERSHIP_HEADER: &str = "tick,robot,event,leader,separation,bearing";

/// What happened to a robot at a tick boundary, in `membership.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MembershipEvent {
    /// The robot is in the run from this tick on, with the row's slot.
    Joined,
    /// The robot left; its last row is at the tick before.
    Left,
    /// The robot follows the row's leader, with the row's slot, from this tick on.
    Relinked,
}

impl std::fmt::Display for MembershipEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MembershipEvent::Joined => "joined",
            MembershipEvent::Left => "left",
            MembershipEvent::Relinked => "relinked",
        })
    }
}

/// One row of `membership.csv`: a join, a removal or a reassignment at a tick boundary, so
/// that a run's readers (replay, `plot`, `report`) know who follows whom after `scenario.toml`
/// (written at the start) stops telling. The robots of the scenario have no rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MembershipRow {
    /// The tick boundary: the first tick of the change.
    pub tick: u64,
    /// The robot.
    pub robot: u32,
    /// What happened.
    pub event: MembershipEvent,
    /// The robot's leader, desired separation `l_d` (m) and bearing `psi_d` (rad) from this
    /// tick on; `None` (empty cells) for [`MembershipEvent::Left`].
    pub slot: Option<plant::Slot>,
}

impl CsvRow for MembershipRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = match self.slot {
            Some(s) => writeln!(
                out,
                "{},{},{},{},{},{}",
                self.tick, self.robot, self.event, s.leader, s.separation, s.bearing
            ),
            None => writeln!(out, "{},{},{},,,", self.tick, self.robot, self.event),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// Writes a CSV file in whole ticks: rows are buffered and handed to the writer (and flushed
/// through it) only as every row of the ticks so far, so a log cut short by a crash, a
/// `kill -9` or Ctrl-C still parses and ends with a complete tick.
///
/// A write that fails (a full disk) may have left part of its bytes in the file: the log then
/// writes nothing more (every later write returns the first error again), so that the file holds
/// whole ticks up to a cut, and [`cut_to_common_tick`] can cut it back to the last whole tick.
pub struct CsvLog<W: Write> {
    out: W,
    buf: Vec<u8>,
    /// The tick of the last buffered row.
    tick: Option<u64>,
    /// The first failed write, returned again by every later one.
    failed: Option<(io::ErrorKind, String)>,
}

/// Buffered bytes after which [`CsvLog::push`] writes them out.
const FLUSH_AT: usize = 1 << 16;

impl<W: Write> CsvLog<W> {
    /// Starts a log on `out` by writing `header`.
    pub fn new(mut out: W, header: &str) -> io::Result<Self> {
        writeln!(out, "{header}")?;
        out.flush()?;
        Ok(Self {
            out,
            buf: Vec::with_capacity(2 * FLUSH_AT),
            tick: None,
            failed: None,
        })
    }

    /// Adds one row; rows come in tick order. Once [`FLUSH_AT`] bytes are buffered, the first
    /// row of a new tick writes out the ticks before it.
    pub fn push(&mut self, row: &impl CsvRow) -> io::Result<()> {
        if self.buf.len() >= FLUSH_AT && self.tick != Some(row.tick()) {
            self.flush()?;
        }
        self.buffer(row);
        Ok(())
    }

    /// Adds one row to the buffer only: the caller flushes ([`RunLog`] flushes its logs
    /// together, at one tick boundary).
    fn buffer(&mut self, row: &impl CsvRow) {
        self.tick = Some(row.tick());
        row.write_csv(&mut self.buf);
    }

    /// Writes every buffered row out and flushes the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        if let Some((kind, message)) = &self.failed {
            return Err(io::Error::new(*kind, message.clone()));
        }
        let written = self
            .out
            .write_all(&self.buf)
            .and_then(|()| self.out.flush());
        if let Err(e) = &written {
            self.failed = Some((e.kind(), e.to_string()));
        }
        written?;
        self.buf.clear();
        Ok(())
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.flush()?;
        Ok(self.out)
    }
}

/// A log file, buffered, that names itself in every error: `cannot write out/trajectory.csv: No
/// space left on device`, never a bare `No space left on device` that leaves the user to guess
/// which output failed.
pub struct LogFile {
    out: BufWriter<Disk>,
    path: PathBuf,
}

/// The environment variable that gives the logs of a process a disk of that many bytes: once
/// they have written as many in all, every write fails as on a full disk (`No space left on
/// device`), after writing the part that fits. For the tests of a full disk where no small
/// file system can be mounted (not root); unset, the logs write to the real disk only.
pub const DISK_BYTES_ENV: &str = "FORMATION_TEST_LOG_DISK_BYTES";

/// What is left of the [`DISK_BYTES_ENV`] disk, if one is set.
fn disk_left() -> Option<&'static std::sync::atomic::AtomicU64> {
    static LEFT: std::sync::OnceLock<Option<std::sync::atomic::AtomicU64>> =
        std::sync::OnceLock::new();
    LEFT.get_or_init(|| {
        let bytes = std::env::var(DISK_BYTES_ENV).ok()?.parse().ok()?;
        Some(std::sync::atomic::AtomicU64::new(bytes))
    })
    .as_ref()
}

/// A log's file, on the [`DISK_BYTES_ENV`] disk when one is set.
struct Disk(File);

impl Write for Disk {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let Some(left) = disk_left() else {
            return self.0.write(buf);
        };
        use std::sync::atomic::Ordering::SeqCst;
        let fits = (buf.len() as u64).min(left.load(SeqCst)) as usize;
        if fits == 0 && !buf.is_empty() {
            return Err(io::Error::from_raw_os_error(ENOSPC));
        }
        let n = self.0.write(&buf[..fits])?;
        left.fetch_sub(n as u64, SeqCst);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

/// `ENOSPC` (No space left on device) on Linux.
const ENOSPC: i32 = 28;

impl LogFile {
    /// Creates (or truncates) the file at `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| named("cannot create", path, e))?;
        Ok(Self {
            out: BufWriter::new(Disk(file)),
            path: path.to_path_buf(),
        })
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `e` with what was done to which file.
fn named(doing: &str, path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{doing} {}: {e}", path.display()))
}

impl Write for LogFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out
            .write(buf)
            .map_err(|e| named("cannot write", &self.path, e))
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.out
            .write_all(buf)
            .map_err(|e| named("cannot write", &self.path, e))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out
            .flush()
            .map_err(|e| named("cannot write", &self.path, e))
    }
}

impl RunLog<LogFile> {
    /// Creates `trajectory` and `adaptation` and, if given, `link` and `warnings`, and starts the
    /// logs in them.
    pub fn create(
        trajectory: &Path,
        adaptation: &Path,
        link: Option<&Path>,
        warnings: Option<&Path>,
    ) -> io::Result<Self> {
        let mut log = Self::new(LogFile::create(trajectory)?, LogFile::create(adaptation)?)?;
        if let Some(p) = link {
            log = log.with_link(LogFile::create(p)?)?;
        }
        if let Some(p) = warnings {
            log = log.with_warnings(LogFile::create(p)?)?;
        }
        Ok(log)
    }
}

/// The logs of a run: `trajectory.csv` (SPEC section 8), `adaptation.csv`, and `link.csv` when
/// the link is delayed or lossy.
pub struct RunLog<W: Write> {
    /// `trajectory.csv`.
    pub trajectory: CsvLog<W>,
    /// `adaptation.csv`.
    pub adaptation: CsvLog<W>,
    /// `link.csv`, if kept.
    pub link: Option<CsvLog<W>>,
    /// `warnings.csv`, if kept (a scenario with a law that warns).
    pub warnings: Option<CsvLog<W>>,
    /// `membership.csv`, if kept.
    pub membership: Option<CsvLog<W>>,
    /// The tick of the last row pushed.
    tick: Option<u64>,
}

impl<W: Write> RunLog<W> {
    /// Starts both logs.
    pub fn new(trajectory: W, adaptation: W) -> io::Result<Self> {
        Ok(Self {
            trajectory: CsvLog::new(trajectory, TRAJECTORY_HEADER)?,
            adaptation: CsvLog::new(adaptation, ADAPTATION_HEADER)?,
            link: None,
            warnings: None,
            membership: None,
            tick: None,
        })
    }

    /// Also keeps `warnings.csv` on `events`.
    pub fn with_warnings(mut self, warnings: W) -> io::Result<Self> {
        self.warnings = Some(CsvLog::new(warnings, WARNINGS_HEADER)?);
        Ok(self)
    }

    /// Adds warning rows (if `warnings.csv` is kept).
    pub fn push_warnings(&mut self, rows: &[WarningRow]) -> io::Result<()> {
        match &mut self.warnings {
            Some(log) => {
                rows.iter().for_each(|r| log.buffer(r));
                Ok(())
            }
            None => Ok(()),
        }
    }

    /// Also keeps `link.csv` on `link`.
    pub fn with_link(mut self, link: W) -> io::Result<Self> {
        self.link = Some(CsvLog::new(link, LINK_HEADER)?);
        Ok(self)
    }

    /// Also keeps `membership.csv` on `membership`.
    pub fn with_membership(mut self, membership: W) -> io::Result<Self> {
        self.membership = Some(CsvLog::new(membership, MEMBERSHIP_HEADER)?);
        Ok(self)
    }

    /// Logs a change of membership at once (flushed: changes are rare, and a live view reads
    /// the file while the run goes on), if `membership.csv` is kept.
    pub fn push_membership(&mut self, row: &MembershipRow) -> io::Result<()> {
        if let Some(e) = self.failure() {
            return Err(e);
        }
        match &mut self.membership {
            Some(log) => {
                log.push(row)?;
                log.flush()
            }
            None => Ok(()),
        }
    }

    /// Adds one robot's rows of one tick (its link row only if `link.csv` is kept). Once
    /// `trajectory.csv` has [`FLUSH_AT`] bytes buffered, the first row of a new tick writes out
    /// the ticks before it to every log at once, so that the files on disk differ by at most the
    /// one write under way when a run is cut short.
    pub fn push(
        &mut self,
        row: &TrajectoryRow,
        nn: &AdaptationRow,
        link: Option<&LinkRow>,
    ) -> io::Result<()> {
        if self.tick != Some(row.tick) && self.trajectory.buf.len() >= FLUSH_AT {
            self.flush_ticks()?;
        }
        self.tick = Some(row.tick);
        self.trajectory.buffer(row);
        self.adaptation.buffer(nn);
        if let (Some(log), Some(l)) = (&mut self.link, link) {
            log.buffer(l);
        }
        Ok(())
    }

    /// Writes out the buffered rows of every log but `membership.csv` (written at once): the
    /// small ones first, so that a disk that fills on the way cuts `trajectory.csv`, the largest,
    /// and the others hold its ticks. Once a write of any log has failed, nothing more is
    /// written to any (the first error is returned again).
    fn flush_ticks(&mut self) -> io::Result<()> {
        if let Some(e) = self.failure() {
            return Err(e);
        }
        for log in [&mut self.warnings, &mut self.link].into_iter().flatten() {
            log.flush()?;
        }
        self.adaptation.flush()?;
        self.trajectory.flush()
    }

    /// The first failed write of its logs, if one failed.
    fn failure(&self) -> Option<io::Error> {
        [&self.trajectory, &self.adaptation]
            .into_iter()
            .chain(
                [&self.link, &self.warnings, &self.membership]
                    .into_iter()
                    .flatten(),
            )
            .find_map(|l| l.failed.as_ref())
            .map(|(kind, message)| io::Error::new(*kind, message.clone()))
    }

    /// Flushes every log.
    pub fn finish(mut self) -> io::Result<()> {
        self.flush_ticks()?;
        match &mut self.membership {
            Some(m) => m.flush(),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_row_names_its_event_and_leaves_what_it_lacks_empty() {
        let mut out = vec![];
        WarningRow {
            tick: 7,
            t: 0.007,
            robot: 2,
            leader: Some(1),
            event: WarningKind::SeparationMismatch,
            separation: Some(3.5),
        }
        .write_csv(&mut out);
        WarningRow {
            tick: 9,
            t: 0.009,
            robot: 2,
            leader: None,
            event: WarningKind::SeparationMismatchEnd,
            separation: None,
        }
        .write_csv(&mut out);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "7,0.007,2,1,separation-mismatch,3.5\n9,0.009,2,,separation-mismatch-end,\n"
        );
        assert_eq!(WARNINGS_HEADER.split(',').count(), 6);
    }

    #[test]
    fn a_non_finite_number_is_refused_naming_line_and_column() {
        let text = format!(
            "{TRAJECTORY_HEADER}\n0,0,0,1,2,3,0,0,1,1,,,0,0,0\n1,0.001,0,NaN,2,3,0,0,1,1,,,0,0,0\n"
        );
        let e = parse_trajectory(&text).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 3: column 4 (x): `NaN` is not a finite number"
        );
        let text = format!("{ADAPTATION_HEADER}\n0,0,0,1,inf,3\n");
        let e = parse_adaptation(&text).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 2: column 5 (w2_norm): `inf` is not a finite number"
        );
        // Huge is not infinite.
        let text = format!("{ADAPTATION_HEADER}\n0,1e300,0,1e308,-1e308,3\n");
        assert_eq!(parse_adaptation(&text).unwrap()[0].w2_norm, Some(-1e308));
    }

    #[test]
    fn a_failed_write_names_its_file() {
        // /dev/full takes the open and refuses every write with ENOSPC.
        let full = Path::new("/dev/full");
        let e = RunLog::create(full, full, None, None)
            .err()
            .expect("a full device");
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(e.to_string().starts_with("cannot write /dev/full: "), "{e}");
        let e = LogFile::create(Path::new("/no/such/dir/t.csv"))
            .err()
            .unwrap();
        assert!(
            e.to_string()
                .starts_with("cannot create /no/such/dir/t.csv: "),
            "{e}"
        );
    }

    #[test]
    fn rows_round_trip_exactly() {
        let row = TrajectoryRow {
            tick: 7,
            t: 0.007,
            robot: 2,
            state: BodyState {
                x: -2.5,
                y: 1.0 / 3.0,
                theta: 1e-300,
                v: -0.0,
                w: 123456.789,
            },
            u: [f64::MIN_POSITIVE, -1.7e-5],
            formation: Some(FormationError {
                separation: 0.1 + 0.2,
                bearing: -std::f64::consts::PI,
            }),
            e: Some([1.0, 2.0, 3.0]),
        };
        let leader = TrajectoryRow {
            formation: None,
            ..row
        };
        let quiet = TrajectoryRow { e: None, ..row };
        let mut text = format!("{TRAJECTORY_HEADER}\n").into_bytes();
        row.write_csv(&mut text);
        leader.write_csv(&mut text);
        quiet.write_csv(&mut text);
        assert!(
            String::from_utf8_lossy(&text).ends_with(",,\n"),
            "no errors: empty cells"
        );
        let back = parse_trajectory(std::str::from_utf8(&text).unwrap()).unwrap();
        assert_eq!(back, vec![row, leader, quiet]);
        assert_eq!(back[0].state.v.to_bits(), (-0.0f64).to_bits());
    }
}

#[cfg(test)]
mod whole_ticks {
    use super::*;

    /// A writer that remembers the length of the file after every flush.
    #[derive(Default)]
    struct Flushes {
        bytes: Vec<u8>,
        at: Vec<usize>,
    }

    impl Write for Flushes {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.bytes.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            self.at.push(self.bytes.len());
            Ok(())
        }
    }

    #[test]
    fn every_flush_ends_with_a_complete_tick() {
        let mut log = CsvLog::new(Flushes::default(), ADAPTATION_HEADER).unwrap();
        for tick in 0..5000 {
            for robot in 0..3 {
                let row = AdaptationRow {
                    tick,
                    t: tick as f64 * 1e-3,
                    robot,
                    w1_norm: Some(0.1),
                    w2_norm: Some(0.2),
                    rho_hat: Some(1.0 / 3.0),
                };
                log.push(&row).unwrap();
            }
        }
        let out = log.finish().unwrap();
        assert!(out.at.len() > 3, "several flushes: {:?}", out.at);
        for &end in &out.at {
            // What a `kill -9` right after this flush would leave on disk.
            let text = std::str::from_utf8(&out.bytes[..end]).unwrap();
            let rows = parse_adaptation(text).unwrap();
            assert_eq!(rows.len() % 3, 0, "cut inside a tick at byte {end}");
            assert!(text.ends_with('\n'));
        }
    }

    /// Two files on one disk of `room` bytes: writes fail once it is full, after writing the
    /// part that fits, as `write(2)` does.
    #[derive(Clone)]
    struct SmallDisk {
        room: std::rc::Rc<std::cell::Cell<usize>>,
        bytes: std::rc::Rc<std::cell::RefCell<Vec<u8>>>,
    }

    impl SmallDisk {
        fn new(room: &std::rc::Rc<std::cell::Cell<usize>>) -> Self {
            Self {
                room: room.clone(),
                bytes: Default::default(),
            }
        }
    }

    impl Write for SmallDisk {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            let n = b.len().min(self.room.get());
            if n == 0 && !b.is_empty() {
                return Err(io::Error::from_raw_os_error(ENOSPC));
            }
            self.room.set(self.room.get() - n);
            self.bytes.borrow_mut().extend_from_slice(&b[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn rows(tick: u64, robot: u32) -> (TrajectoryRow, AdaptationRow) {
        let nn = AdaptationRow {
            tick,
            t: tick as f64 * 1e-3,
            robot,
            w1_norm: Some(0.1),
            w2_norm: Some(0.2),
            rho_hat: Some(1.0 / 3.0),
        };
        let row = TrajectoryRow {
            tick,
            t: nn.t,
            robot,
            state: BodyState {
                x: 1.0,
                y: 2.0,
                theta: 0.5,
                v: 0.25,
                w: 0.125,
            },
            u: [1.0, -1.0],
            formation: None,
            e: None,
        };
        (row, nn)
    }

    #[test]
    fn the_logs_are_written_out_together_and_not_after_a_failed_write() {
        let room = std::rc::Rc::new(std::cell::Cell::new(usize::MAX));
        let (t, a) = (SmallDisk::new(&room), SmallDisk::new(&room));
        let mut log = RunLog::new(t.clone(), a.clone()).unwrap();
        let mut tick = 0;
        // Until the first write out: both files hold the same ticks.
        while t.bytes.borrow().len() < 100 {
            for robot in 0..3 {
                let (row, nn) = rows(tick, robot);
                log.push(&row, &nn, None).unwrap();
            }
            tick += 1;
        }
        let t_rows = parse_trajectory(std::str::from_utf8(&t.bytes.borrow()).unwrap()).unwrap();
        let a_rows = parse_adaptation(std::str::from_utf8(&a.bytes.borrow()).unwrap()).unwrap();
        assert_eq!(t_rows.len(), a_rows.len());
        assert_eq!(t_rows.len() % 3, 0);
        // The disk fills inside the next write out: it fails, and nothing is written after.
        room.set(1000);
        let failed = (tick..tick + 10_000).find_map(|tick| {
            (0..3).find_map(|robot| {
                let (row, nn) = rows(tick, robot);
                log.push(&row, &nn, None).err()
            })
        });
        let e = failed.expect("the disk fills");
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        let written = (t.bytes.borrow().len(), a.bytes.borrow().len());
        room.set(usize::MAX);
        let (row, nn) = rows(tick + 20_000, 0);
        let again = log.push(&row, &nn, None).and_then(|()| log.finish());
        assert_eq!(again.unwrap_err().kind(), io::ErrorKind::StorageFull);
        assert_eq!(
            (t.bytes.borrow().len(), a.bytes.borrow().len()),
            written,
            "no byte after the failed write"
        );
    }

    #[test]
    fn a_set_disk_size_fails_the_writes_beyond_it() {
        // Only this test sets it, and only in a child process: the disk is the process's.
        if std::env::var_os("DISK_CHILD").is_none() {
            let exe = std::env::current_exe().unwrap();
            let st = std::process::Command::new(exe)
                .args([
                    "--exact",
                    "log::whole_ticks::a_set_disk_size_fails_the_writes_beyond_it",
                ])
                .env("DISK_CHILD", "1")
                .env(DISK_BYTES_ENV, "100")
                .status()
                .unwrap();
            assert!(st.success());
            return;
        }
        let p = std::env::temp_dir().join(format!("disk-{}.csv", std::process::id()));
        let mut f = LogFile::create(&p).unwrap();
        f.write_all(&[b'x'; 60]).unwrap();
        f.flush().unwrap();
        let e = f
            .write_all(&[b'y'; 60])
            .and_then(|()| f.flush())
            .unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(e.to_string().contains("No space left on device"), "{e}");
        drop(f);
        assert_eq!(std::fs::read(&p).unwrap().len(), 100);
        let _ = std::fs::remove_file(&p);
    }
}
