//! The writers of the run's CSV logs: [`CsvLog`] buffers one file's rows and writes them out in
//! whole ticks, and stops at its first failed write; [`RunLog`] holds the logs of a run and
//! writes them out together at one tick boundary. The rows are [`super::schema`]'s; the files
//! are [`super::LogFile`]s.

use std::io::{self, Write};

use super::schema::{
    AdaptationRow, CsvRow, LinkRow, MembershipRow, TrajectoryRow, WarningRow, ADAPTATION_HEADER,
    LINK_HEADER, MEMBERSHIP_HEADER, TRAJECTORY_HEADER, WARNINGS_HEADER,
};

/// Writes a CSV file in whole ticks: rows are buffered and handed to the writer (and flushed
/// through it) only as every row of the ticks so far, so a log cut short by a crash, a
/// `kill -9` or Ctrl-C still parses and ends with a complete tick.
///
/// A write that fails (a full disk) may have left part of its bytes in the file: the log then
/// writes nothing more (every later write returns the first error again), so that the file holds
/// whole ticks up to a cut, and [`cut_to_common_tick`](super::cut_to_common_tick) can cut it back to the last whole tick.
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

/// The logs of a run: `trajectory.csv` (docs/model.md §8), `adaptation.csv`, and `link.csv` when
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
mod whole_ticks {
    use super::*;
    use crate::log::file::ENOSPC;
    use crate::log::{parse_adaptation, parse_trajectory};
    use plant::BodyState;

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
}
