//! The logs of a run in either format ([`LogFormat`]): [`Logs`] writes them, CSV ([`RunLog`])
//! or Parquet ([`super::parquet`]), keeping every N-th tick ([`LogOptions::every`]); and
//! [`read_trajectory`] and the others read a run's directory back, in whichever format it was
//! written (found by the files present).
//!
//! With Parquet, the per-tick logs (`trajectory`, `adaptation`, `link`) are directories of
//! parts (`trajectory.parquet/part-00000.parquet`, ...); the event logs (`membership.csv`,
//! `warnings.csv`: a row per change, not per tick, and `membership.csv` read by the live view
//! while the run goes on) stay CSV in both formats.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::file::LogFile;
use super::parquet::{read_parts, ParquetLog, ParquetRow, PART_ROWS};
use super::read::{parse_adaptation, parse_link, parse_trajectory, ParseError};
use super::schema::{
    AdaptationRow, LinkRow, MembershipRow, TrajectoryRow, WarningRow, MEMBERSHIP_HEADER,
    WARNINGS_HEADER,
};
use super::write::{CsvLog, RunLog};
use crate::rows::RowsSlice;

/// The format of the per-tick logs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LogFormat {
    /// `trajectory.csv`, `adaptation.csv`, `link.csv`.
    #[default]
    Csv,
    /// `trajectory.parquet/`, `adaptation.parquet/`, `link.parquet/`, each in parts.
    Parquet,
}

impl std::fmt::Display for LogFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LogFormat::Csv => "csv",
            LogFormat::Parquet => "parquet",
        })
    }
}

impl std::str::FromStr for LogFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "csv" => Ok(LogFormat::Csv),
            "parquet" => Ok(LogFormat::Parquet),
            _ => Err(format!("`{s}` is not a log format (csv or parquet)")),
        }
    }
}

/// How a run logs: the format, and which ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogOptions {
    /// The per-tick logs' format.
    pub format: LogFormat,
    /// Log every `every`-th tick (ticks 0, N, 2N, ...); 1: every tick. The event logs keep
    /// every event.
    pub every: u64,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            format: LogFormat::Csv,
            every: 1,
        }
    }
}

/// Where a run's logs go, by their CSV names (`DIR/trajectory.csv`); in Parquet a per-tick
/// log is the directory of that name with `.parquet` for `.csv` ([`parquet_dir`]).
#[derive(Debug, Clone)]
pub struct LogPaths {
    /// `trajectory.csv` (docs/model.md §8).
    pub trajectory: PathBuf,
    /// `adaptation.csv`.
    pub adaptation: PathBuf,
    /// `link.csv`, if kept.
    pub link: Option<PathBuf>,
    /// `warnings.csv`, if kept.
    pub warnings: Option<PathBuf>,
    /// `membership.csv`: the joins, removals and reassignments.
    pub membership: PathBuf,
}

/// The Parquet directory of a per-tick log's CSV path: `out/trajectory.parquet` of
/// `out/trajectory.csv`.
pub fn parquet_dir(csv: &Path) -> PathBuf {
    csv.with_extension("parquet")
}

/// Removes the per-tick log at `csv` in the other format than `format`, so that a directory
/// holds one run's logs in one format.
fn remove_other(csv: &Path, format: LogFormat) -> io::Result<()> {
    let gone = |r: io::Result<()>| match r {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    };
    match format {
        LogFormat::Csv => gone(fs::remove_dir_all(parquet_dir(csv))),
        LogFormat::Parquet => gone(fs::remove_file(csv)),
    }
}

/// The Parquet logs of a run.
pub struct ParquetRunLog {
    trajectory: ParquetLog<TrajectoryRow>,
    adaptation: ParquetLog<AdaptationRow>,
    link: Option<ParquetLog<LinkRow>>,
    warnings: Option<CsvLog<LogFile>>,
    membership: CsvLog<LogFile>,
    tick: Option<u64>,
}

impl ParquetRunLog {
    /// Closes the part under way of every per-tick log (the smaller ones first, as the CSV
    /// logs are flushed) and flushes `warnings.csv` with them.
    fn close_parts(&mut self) -> io::Result<()> {
        if let Some(e) = self.failure() {
            return Err(e);
        }
        if let Some(w) = &mut self.warnings {
            w.flush()?;
        }
        if let Some(l) = &mut self.link {
            l.close_part()?;
        }
        self.adaptation.close_part()?;
        self.trajectory.close_part()
    }

    fn failure(&self) -> Option<io::Error> {
        self.trajectory
            .failed()
            .or_else(|| self.adaptation.failed())
            .or_else(|| self.link.as_ref().and_then(|l| l.failed()))
    }
}

#[allow(clippy::large_enum_variant)] // one per run
enum Kind {
    Csv(RunLog<LogFile>),
    Parquet(Box<ParquetRunLog>),
}

/// The logs of a run, in either format, keeping every [`LogOptions::every`]-th tick.
pub struct Logs {
    kind: Kind,
    every: u64,
}

impl Logs {
    /// Creates the logs at `paths` (and removes those of the other format).
    pub fn create(paths: &LogPaths, options: LogOptions) -> io::Result<Self> {
        let per_tick = [Some(&paths.trajectory), Some(&paths.adaptation)]
            .into_iter()
            .chain([paths.link.as_ref()])
            .flatten();
        for p in per_tick {
            remove_other(p, options.format)?;
        }
        let kind = match options.format {
            LogFormat::Csv => Kind::Csv(
                RunLog::create(
                    &paths.trajectory,
                    &paths.adaptation,
                    paths.link.as_deref(),
                    paths.warnings.as_deref(),
                )?
                .with_membership(LogFile::create(&paths.membership)?)?,
            ),
            LogFormat::Parquet => Kind::Parquet(Box::new(ParquetRunLog {
                trajectory: ParquetLog::create(&parquet_dir(&paths.trajectory))?,
                adaptation: ParquetLog::create(&parquet_dir(&paths.adaptation))?,
                link: match &paths.link {
                    Some(p) => Some(ParquetLog::create(&parquet_dir(p))?),
                    None => None,
                },
                warnings: match &paths.warnings {
                    Some(p) => Some(CsvLog::new(LogFile::create(p)?, WARNINGS_HEADER)?),
                    None => None,
                },
                membership: CsvLog::new(LogFile::create(&paths.membership)?, MEMBERSHIP_HEADER)?,
                tick: None,
            })),
        };
        Ok(Self {
            kind,
            every: options.every.max(1),
        })
    }

    /// Adds one robot's rows of one tick, if the tick is logged (see [`RunLog::push`]).
    pub fn push(
        &mut self,
        row: &TrajectoryRow,
        nn: &AdaptationRow,
        link: Option<&LinkRow>,
    ) -> io::Result<()> {
        if !row.tick.is_multiple_of(self.every) {
            return Ok(());
        }
        match &mut self.kind {
            Kind::Csv(log) => log.push(row, nn, link),
            Kind::Parquet(log) => {
                if log.tick != Some(row.tick) && log.trajectory.rows() >= PART_ROWS {
                    log.close_parts()?;
                }
                log.tick = Some(row.tick);
                log.trajectory.push(row);
                log.adaptation.push(nn);
                if let (Some(l), Some(r)) = (&mut log.link, link) {
                    l.push(r);
                }
                Ok(())
            }
        }
    }

    /// Adds the rows of `rows`, tick by tick, those of the ticks that are logged: the same logs
    /// as [`push`](Self::push) row by row (the same bytes, written out at the same ticks), but
    /// a large tick's CSV rows are formatted on rayon's pool (as the plant's robots are stepped,
    /// plant::parallel), and a Parquet part of many rows is encoded a column to a task.
    pub fn push_rows(&mut self, rows: RowsSlice<'_>) -> io::Result<()> {
        let every = self.every;
        let mut logged = rows
            .ticks()
            .filter(|tick| tick.trajectory[0].tick.is_multiple_of(every));
        match &mut self.kind {
            Kind::Csv(log) => logged.try_for_each(|tick| log.push_rows(tick)),
            Kind::Parquet(log) => logged.try_for_each(|tick| {
                let k = tick.trajectory[0].tick;
                if log.tick != Some(k) && log.trajectory.rows() >= PART_ROWS {
                    log.close_parts()?;
                }
                log.tick = Some(k);
                tick.trajectory.iter().for_each(|r| log.trajectory.push(r));
                tick.adaptation.iter().for_each(|r| log.adaptation.push(r));
                if let Some(l) = &mut log.link {
                    tick.link.iter().for_each(|r| l.push(r));
                }
                Ok(())
            }),
        }
    }

    /// Adds warning rows (if `warnings.csv` is kept): every one, whatever ticks are logged.
    pub fn push_warnings(&mut self, rows: &[WarningRow]) -> io::Result<()> {
        match &mut self.kind {
            Kind::Csv(log) => log.push_warnings(rows),
            Kind::Parquet(log) => {
                if let Some(w) = &mut log.warnings {
                    for r in rows {
                        w.push(r)?;
                    }
                }
                Ok(())
            }
        }
    }

    /// Logs a change of membership at once (flushed).
    pub fn push_membership(&mut self, row: &MembershipRow) -> io::Result<()> {
        match &mut self.kind {
            Kind::Csv(log) => log.push_membership(row),
            Kind::Parquet(log) => {
                if let Some(e) = log.failure() {
                    return Err(e);
                }
                log.membership.push(row)?;
                log.membership.flush()
            }
        }
    }

    /// Writes out every log.
    pub fn finish(self) -> io::Result<()> {
        match self.kind {
            Kind::Csv(log) => log.finish(),
            Kind::Parquet(mut log) => {
                log.close_parts()?;
                log.membership.flush()
            }
        }
    }
}

/// Why a run's log could not be read: the file (or part) and what is wrong.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct ReadError {
    /// The file: `out/trajectory.csv`, `out/trajectory.parquet/part-00003.parquet`.
    pub path: PathBuf,
    /// What is wrong (a CSV error names the line).
    pub problem: String,
    /// Whether the log is not there at all (in neither format).
    pub missing: bool,
}

/// The path of the log `name` (`trajectory`) in `dir` as it is: the Parquet directory if there
/// is one, else the CSV file.
pub fn log_path(dir: &Path, name: &str) -> PathBuf {
    let parquet = dir.join(format!("{name}.parquet"));
    if parquet.is_dir() {
        parquet
    } else {
        dir.join(format!("{name}.csv"))
    }
}

/// The format the run in `dir` logged in (by the files present).
pub fn format_of(dir: &Path) -> LogFormat {
    if dir.join("trajectory.parquet").is_dir() {
        LogFormat::Parquet
    } else {
        LogFormat::Csv
    }
}

fn read_log<R: ParquetRow>(
    dir: &Path,
    name: &str,
    parse: fn(&str) -> Result<Vec<R>, ParseError>,
) -> Result<Vec<R>, ReadError> {
    let path = log_path(dir, name);
    if path.is_dir() {
        return read_parts::<R>(&path).map_err(|(path, problem)| ReadError {
            path,
            problem,
            missing: false,
        });
    }
    let text = fs::read_to_string(&path).map_err(|e| ReadError {
        path: path.clone(),
        missing: e.kind() == io::ErrorKind::NotFound,
        problem: format!("cannot read it: {e}"),
    })?;
    parse(&text).map_err(|e| ReadError {
        path,
        problem: e.to_string(),
        missing: false,
    })
}

/// The rows of the run's trajectory log in `dir` (`trajectory.csv` or `trajectory.parquet/`).
pub fn read_trajectory(dir: &Path) -> Result<Vec<TrajectoryRow>, ReadError> {
    read_log(dir, "trajectory", parse_trajectory)
}

/// The rows of the run's adaptation log in `dir`.
pub fn read_adaptation(dir: &Path) -> Result<Vec<AdaptationRow>, ReadError> {
    read_log(dir, "adaptation", parse_adaptation)
}

/// The rows of the run's link log in `dir`.
pub fn read_link(dir: &Path) -> Result<Vec<LinkRow>, ReadError> {
    read_log(dir, "link", parse_link)
}
