//! The run's logs: `trajectory.csv` of docs/model.md §8 (one CSV row per tick and robot),
//! `adaptation.csv`, `link.csv` and `membership.csv`, written in whole ticks; and their one
//! typed reader ([`read`]).
//!
//! The schema of the rows (each file's header, its row type, how a row is formatted) is in
//! `schema`; the writers (buffering in whole ticks, the logs of a run written out together) in
//! `write`; the files (errors that name them, the test disk of [`DISK_BYTES_ENV`]) in `file`;
//! the reader in `read` and the cut back to a common tick in `cut`. `logs` writes and reads
//! either format (`--log-format csv|parquet`), `parquet` is the Parquet form in parts.

mod cut;
mod file;
mod logs;
pub mod parquet;
mod read;
mod schema;
mod write;

pub use cut::{cut_to_common_tick, Kept, KeptFile, EVENT_LOGS, PER_TICK_LOGS};

pub use read::{
    parse_adaptation, parse_link, parse_membership, parse_trajectory, row_ticks, ParseError,
};

pub use file::{LogFile, DISK_BYTES_ENV};
pub use logs::{
    format_of, log_path, parquet_dir, read_adaptation, read_link, read_trajectory, LogFormat,
    LogOptions, LogPaths, Logs, ReadError,
};
pub use schema::{
    AdaptationRow, CsvRow, LinkRow, MembershipEvent, MembershipRow, TrajectoryRow, WarningKind,
    WarningRow, ADAPTATION_HEADER, LINK_HEADER, MEMBERSHIP_HEADER, TRAJECTORY_HEADER,
    WARNINGS_HEADER,
};
pub use write::{CsvLog, RunLog};
