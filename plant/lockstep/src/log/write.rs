//! The writers of the run's CSV logs: [`CsvLog`] buffers one file's rows and writes them out in
//! whole ticks, and stops at its first failed write; [`RunLog`] holds the logs of a run and
//! writes them out together at one tick boundary. The rows are [`super::schema`]'s; the files
//! are [`super::LogFile`]s.
//!
//! A large tick's rows are formatted on rayon's pool ([`format_rows`]), in chunks whose bytes
//! are joined in row order: the file is the same, byte for byte, on any number of threads.

use std::io::{self, Write};

use rayon::prelude::*;

use crate::rows::RowsSlice;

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
    /// The buffers of a large tick's chunks ([`format_rows`]), kept from tick to tick.
    chunks: Vec<Vec<u8>>,
    /// The tick of the last buffered row.
    tick: Option<u64>,
    /// The first failed write, returned again by every later one.
    failed: Option<(io::ErrorKind, String)>,
}

/// Buffered bytes after which [`CsvLog::push`] writes them out.
const FLUSH_AT: usize = 1 << 16;

/// Rows formatted by one task when a tick's rows are spread over threads ([`format_rows`]):
/// about 35 kB of `trajectory.csv`, so that a tick of 1000 robots makes 8 tasks, enough to
/// even out the threads, and a task is worth handing to another thread.
const CHUNK_ROWS: usize = 128;

/// Appends `rows` to `out`, formatted ([`CsvRow::write_csv`]): the bytes of formatting one row
/// after another, on any number of threads. At least [`plant::parallel::PARALLEL_FROM`] rows
/// (a large tick, as the plant counts robots) are spread over rayon's pool: each chunk of
/// [`CHUNK_ROWS`] into its own buffer of `chunks` (kept for the next call), the buffers then
/// appended in row order, so the rows stay in tick and robot-id order (docs/model.md §8). Fewer
/// rows, or a pool of one thread (`--threads 1`), are formatted on the calling thread.
pub(super) fn format_rows<R: CsvRow + Sync>(
    rows: &[R],
    out: &mut Vec<u8>,
    chunks: &mut Vec<Vec<u8>>,
) {
    if plant::parallel::is_parallel(rows.len()) {
        format_in_chunks(rows, CHUNK_ROWS, out, chunks);
    } else {
        rows.iter().for_each(|r| r.write_csv(out));
    }
}

/// [`format_rows`] on rayon's pool, `chunk` rows to a task, whatever the number of rows.
fn format_in_chunks<R: CsvRow + Sync>(
    rows: &[R],
    chunk: usize,
    out: &mut Vec<u8>,
    chunks: &mut Vec<Vec<u8>>,
) {
    let n = rows.len().div_ceil(chunk);
    if chunks.len() < n {
        chunks.resize_with(n, Vec::new);
    }
    chunks[..n]
        .par_iter_mut()
        .zip(rows.par_chunks(chunk))
        .for_each(|(buf, rows)| {
            buf.clear();
            rows.iter().for_each(|r| r.write_csv(buf));
        });
    out.reserve(chunks[..n].iter().map(Vec::len).sum());
    for buf in &chunks[..n] {
        out.extend_from_slice(buf);
    }
}

impl<W: Write> CsvLog<W> {
    /// Starts a log on `out` by writing `header`.
    pub fn new(mut out: W, header: &str) -> io::Result<Self> {
        writeln!(out, "{header}")?;
        out.flush()?;
        Ok(Self {
            out,
            buf: Vec::with_capacity(2 * FLUSH_AT),
            chunks: Vec::new(),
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

    /// Adds rows (in tick order) to the buffer only, as [`buffer`](Self::buffer) one after
    /// another would, those of a large tick formatted on rayon's pool ([`format_rows`]).
    fn buffer_rows<R: CsvRow + Sync>(&mut self, rows: &[R]) {
        if let Some(last) = rows.last() {
            self.tick = Some(last.tick());
            format_rows(rows, &mut self.buf, &mut self.chunks);
        }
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

    /// Adds the rows of `rows`, tick by tick: the same bytes, and the same writes out at the
    /// same tick boundaries, as [`push`](Self::push) row by row, but a large tick's rows are
    /// formatted on rayon's pool ([`format_rows`]).
    pub fn push_rows(&mut self, rows: RowsSlice<'_>) -> io::Result<()> {
        for tick in rows.ticks() {
            let k = tick.trajectory[0].tick;
            if self.tick != Some(k) && self.trajectory.buf.len() >= FLUSH_AT {
                self.flush_ticks()?;
            }
            self.tick = Some(k);
            self.trajectory.buffer_rows(tick.trajectory);
            self.adaptation.buffer_rows(tick.adaptation);
            if let Some(log) = &mut self.link {
                log.buffer_rows(tick.link);
            }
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

#[cfg(test)]
mod on_threads {
    use super::*;
    use crate::log::parse_trajectory;
    use crate::rows::TickRows;
    use plant::{BodyState, FormationError};

    /// Runs `f` on a pool of `threads` threads, as `--threads` makes the global one.
    fn on<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    /// The rows of `ticks` ticks of `robots` robots, with numbers of every length, a leader
    /// (robot 0) without formation errors, and a link row for every odd robot.
    fn tick_rows(ticks: u64, robots: u32) -> TickRows {
        let mut rows = TickRows::default();
        for tick in 0..ticks {
            let t = tick as f64 * 1e-3;
            for robot in 0..robots {
                let r = f64::from(robot);
                rows.trajectory.push(TrajectoryRow {
                    tick,
                    t,
                    robot,
                    state: BodyState {
                        x: -0.7 * r + t / 3.0,
                        y: 1e-7 * r,
                        theta: (r + t).sin(),
                        v: if robot % 5 == 0 { 0.0 } else { 1.0 / r },
                        w: 123456.789 * t,
                    },
                    u: [r.sqrt(), -t],
                    formation: (robot > 0).then_some(FormationError {
                        separation: 0.1 + 0.2 * r,
                        bearing: -std::f64::consts::PI / r,
                    }),
                    e: (robot % 3 != 1).then_some([t, r, 1.0 / 3.0]),
                });
                rows.adaptation.push(AdaptationRow {
                    tick,
                    t,
                    robot,
                    w1_norm: Some(r / 7.0),
                    w2_norm: (robot % 2 == 0).then_some(t * r),
                    rho_hat: Some(1e-300 * r),
                });
                if robot % 2 == 1 {
                    rows.link.push(LinkRow {
                        tick,
                        t,
                        robot,
                        leader: robot - 1,
                        sent: tick.checked_sub(u64::from(robot % 4)),
                    });
                }
            }
        }
        rows
    }

    fn one_by_one<R: CsvRow>(rows: &[R]) -> Vec<u8> {
        let mut out = b"header\n".to_vec();
        rows.iter().for_each(|r| r.write_csv(&mut out));
        out
    }

    #[test]
    fn rows_formatted_in_chunks_are_the_bytes_of_one_row_after_another() {
        let rows = tick_rows(1, 1001);
        let all = &rows.trajectory;
        // Empty, one row, one short of a chunk, a chunk, one over, not a multiple of the chunk,
        // the whole.
        for n in [0, 1, 127, 128, 129, 300, 1001] {
            let want = one_by_one(&all[..n]);
            for chunk in [1, 7, CHUNK_ROWS, 2000] {
                for threads in [1, 2, 3] {
                    let (mut out, mut chunks) = (b"header\n".to_vec(), Vec::new());
                    on(threads, || {
                        format_in_chunks(&all[..n], chunk, &mut out, &mut chunks)
                    });
                    assert!(
                        out == want,
                        "{n} rows in chunks of {chunk} on {threads} threads"
                    );
                }
            }
        }
    }

    #[test]
    fn kept_chunk_buffers_add_nothing_of_an_earlier_tick() {
        let rows = tick_rows(1, 1000);
        let (mut out, mut chunks) = (b"header\n".to_vec(), Vec::new());
        on(3, || {
            format_rows(&rows.trajectory, &mut out, &mut chunks);
            // A smaller tick after a larger one: 3 of the 8 buffers, the rest still full.
            out.truncate(7);
            format_rows(&rows.trajectory[..300], &mut out, &mut chunks);
            // And one below the threshold, then one row.
            format_rows(&rows.trajectory[..5], &mut out, &mut chunks);
            format_rows(&rows.trajectory[..1], &mut out, &mut chunks);
        });
        let mut want = one_by_one(&rows.trajectory[..300]);
        rows.trajectory[..5]
            .iter()
            .for_each(|r| r.write_csv(&mut want));
        rows.trajectory[0].write_csv(&mut want);
        assert!(out == want);
        let text = std::str::from_utf8(&out[7..]).unwrap();
        let back = parse_trajectory(&format!("{TRAJECTORY_HEADER}\n{text}")).unwrap();
        assert_eq!(back.len(), 306);
    }

    /// A writer that remembers the length of the file after every flush.
    #[derive(Clone, Default)]
    struct Flushes {
        bytes: std::sync::Arc<std::sync::Mutex<(Vec<u8>, Vec<usize>)>>,
    }

    impl Write for Flushes {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.bytes.lock().unwrap().0.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            let mut f = self.bytes.lock().unwrap();
            let n = f.0.len();
            f.1.push(n);
            Ok(())
        }
    }

    /// The bytes and flush points of the three logs of `rows` pushed by `push`.
    fn logged(
        rows: &TickRows,
        push: impl Fn(&mut RunLog<Flushes>, &TickRows),
    ) -> [(Vec<u8>, Vec<usize>); 3] {
        let files = [(); 3].map(|()| Flushes::default());
        let mut log = RunLog::new(files[0].clone(), files[1].clone())
            .unwrap()
            .with_link(files[2].clone())
            .unwrap();
        push(&mut log, rows);
        log.finish().unwrap();
        files.map(|f| f.bytes.lock().unwrap().clone())
    }

    #[test]
    fn a_large_run_logs_the_same_bytes_and_flushes_on_one_thread_and_on_three() {
        // 300 robots (above plant::parallel::PARALLEL_FROM), 40 ticks: several writes out.
        let rows = tick_rows(40, 300);
        let by_row = logged(&rows, |log, rows| {
            for (row, nn, link) in rows.iter() {
                log.push(row, nn, link).unwrap();
            }
        });
        assert!(by_row[0].1.len() > 3, "several flushes: {:?}", by_row[0].1);
        assert_eq!(
            by_row[2].0.iter().filter(|&&b| b == b'\n').count(),
            1 + 40 * 150
        );
        for threads in [1, 2, 3] {
            // Tick by tick, as `simulate` pushes them.
            let by_tick = on(threads, || {
                logged(&rows, |log, rows| {
                    for tick in rows.as_slice().ticks() {
                        log.push_rows(tick).unwrap();
                    }
                })
            });
            assert!(by_tick == by_row, "tick by tick on {threads} threads");
            // Every tick at once; and the first rows of each tick one by one, the rest
            // together, as the plant process writes them.
            let at_once = on(threads, || {
                logged(&rows, |log, rows| log.push_rows(rows.as_slice()).unwrap())
            });
            assert!(at_once == by_row, "at once on {threads} threads");
            let mixed = on(threads, || {
                logged(&rows, |log, rows| {
                    for k in 0..40 {
                        let mut tick = TickRows::default();
                        let range = k * 300..(k + 1) * 300;
                        tick.trajectory
                            .extend_from_slice(&rows.trajectory[range.clone()]);
                        tick.adaptation.extend_from_slice(&rows.adaptation[range]);
                        tick.link
                            .extend(rows.link.iter().filter(|l| l.tick == k as u64));
                        let first = k % 7;
                        for (row, nn, link) in tick.iter().take(first) {
                            log.push(row, nn, link).unwrap();
                        }
                        log.push_rows(tick.slice_from(first)).unwrap();
                    }
                })
            });
            assert!(mixed == by_row, "mixed on {threads} threads");
        }
    }
}
