//! The typed configuration of a run, validated once from the flags before anything starts:
//! [`RunConfig`] for every run, [`SpawnConfig`] for a co-simulation. `simulate`, `spawn`,
//! `bench` and `report` all build one of these; nothing downstream re-reads a flag.

use std::path::PathBuf;
use std::time::Duration;

use bus_types::wait::WaitPolicy;
use scenario::Scenario;

use crate::setup::BadInput;

/// The longest timeout or wait a flag may ask for: a day.
pub const MAX_SECONDS: f64 = 86_400.0;

/// Seconds, from a flag or a file, as a [`Duration`]: a number in `(0, MAX_SECONDS]`. The one
/// conversion of seconds to `Duration`, so that no NaN, negative or huge value reaches a sleep
/// or a deadline.
pub fn seconds(value: f64) -> Result<Duration, String> {
    if value > 0.0 && value <= MAX_SECONDS {
        Ok(Duration::from_secs_f64(value))
    } else {
        Err(format!(
            "{value} is not a number of seconds in (0, {MAX_SECONDS}]"
        ))
    }
}

/// A clap parser of [`seconds`].
pub fn parse_seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    seconds(v).map_err(|_| format!("`{s}` is not a number of seconds in (0, {MAX_SECONDS}]"))
}

/// One run: the resolved scenario and where its outputs go.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The scenario, validated, every override applied.
    pub scenario: Scenario,
    /// Output directory.
    pub out: PathBuf,
    /// Simulated seconds per wall second, if paced.
    pub realtime: Option<f64>,
}

impl RunConfig {
    /// An unpaced run of `scenario` into `out`.
    pub fn new(scenario: Scenario, out: PathBuf) -> Self {
        Self {
            scenario,
            out,
            realtime: None,
        }
    }
}

/// Where `bench` wants the plant's timing figures.
#[derive(Clone, Debug)]
pub struct BenchOutput {
    /// The JSON report the plant writes.
    pub report: PathBuf,
    /// Ticks before timing starts.
    pub warmup: u64,
}

/// Processes the user starts by hand (`--external`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Externals {
    /// The plant.
    pub plant: bool,
    /// These robots' agents.
    pub robots: Vec<u32>,
}

impl Externals {
    /// The `--external` values: `plant` or robot ids of `scenario`.
    pub fn parse(flags: &[String], scenario: &Scenario) -> Result<Self, BadInput> {
        let mut e = Externals::default();
        for f in flags {
            if f == "plant" {
                e.plant = true;
                continue;
            }
            match f.parse::<u32>() {
                Ok(id) if scenario.robot(id).is_some() => e.robots.push(id),
                _ => {
                    let ids: Vec<String> =
                        scenario.robots.iter().map(|r| r.id.to_string()).collect();
                    return Err(BadInput::flag(format!(
                        "--external {f}: not `plant` nor a robot id (robots: {})",
                        ids.join(", ")
                    )));
                }
            }
        }
        Ok(e)
    }

    /// Whether anything is started by hand.
    pub fn any(&self) -> bool {
        self.plant || !self.robots.is_empty()
    }
}

/// A co-simulation: the run, and how its processes are started and watched.
#[derive(Clone, Debug)]
pub struct SpawnConfig {
    /// The run.
    pub run: RunConfig,
    /// Simulation name (the bus namespace).
    pub sim: String,
    /// How the processes wait.
    pub wait: WaitPolicy,
    /// Longest wait for one robot's command of a tick.
    pub tick_timeout: Duration,
    /// Longest wait for every agent's hello before tick 0 (`None`: the plant's default, 30 s,
    /// or a day when a process is started by hand).
    pub startup_timeout: Option<Duration>,
    /// Processes started by hand.
    pub externals: Externals,
    /// Where the `plant` and `agent` binaries are.
    pub bin_dir: PathBuf,
    /// Timing for `bench`.
    pub bench: Option<BenchOutput>,
    /// Print nothing but errors while running.
    pub quiet: bool,
}

impl SpawnConfig {
    /// A co-simulation of `run` with the defaults of `spawn`'s flags, its processes in
    /// `bin_dir`.
    pub fn new(run: RunConfig, sim: String, bin_dir: PathBuf) -> Self {
        Self {
            run,
            sim,
            wait: WaitPolicy::Auto,
            tick_timeout: Duration::from_secs(2),
            startup_timeout: None,
            externals: Externals::default(),
            bin_dir,
            bench: None,
            quiet: false,
        }
    }

    /// The startup timeout the plant is given, if not its default.
    pub fn plant_startup_timeout(&self) -> Option<Duration> {
        match (self.startup_timeout, self.externals.any()) {
            (Some(s), _) => Some(s),
            (None, true) => Some(Duration::from_secs_f64(MAX_SECONDS)),
            (None, false) => None,
        }
    }
}

/// The directory of this executable, where `spawn` looks for `plant` and `agent` by default.
pub fn own_bin_dir() -> anyhow::Result<PathBuf> {
    use anyhow::Context as _;
    Ok(std::env::current_exe()
        .context("cannot find the orchestrator's own path")?
        .parent()
        .expect("an executable lives in a directory")
        .to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_positive_finite_and_at_most_a_day() {
        assert_eq!(seconds(0.5), Ok(Duration::from_millis(500)));
        assert_eq!(seconds(MAX_SECONDS), Ok(Duration::from_secs(86_400)));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e30, MAX_SECONDS + 1.0] {
            assert!(seconds(bad).is_err(), "{bad}");
        }
        assert!(parse_seconds("inf").is_err());
        assert!(parse_seconds("x").is_err());
        assert_eq!(parse_seconds("2"), Ok(Duration::from_secs(2)));
    }
}
