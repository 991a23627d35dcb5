//! The plant process: holds every robot body of one simulation and runs the lockstep.
//!
//! Normally started by `orchestrator spawn`; to start it by hand (say, under a debugger), run an
//! orchestrator with `--external plant` and use the command line it prints.

mod driver;
mod ignored;
mod ports;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use bus_types::time::parse_seconds;
use bus_types::{ServiceNames, WaitMode};
use clap::Parser;
use plant::PlantConfig;

/// The physics-plant process of the formation co-simulation: publishes every robot's
/// measurements each tick, waits for every robot's voltages, integrates all bodies (RK4) and
/// writes trajectory.csv.
///
/// Exit codes: 0 finished, 1 failed, 3 stopped on request (log flushed), 4 a robot timed out,
/// 5 a numerical fault (a state or command out of its sanity bounds; log flushed).
#[derive(Debug, Parser)]
#[command(name = "plant", version)]
struct Args {
    /// Simulation name: the bus namespace shared with the orchestrator and agents.
    #[arg(long, default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    sim: String,
    /// Plant configuration (physics and robots), as written by the orchestrator to OUT/plant.toml.
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Where to write the trajectory log (docs/model.md §8).
    #[arg(long, value_name = "FILE")]
    log: PathBuf,
    /// Where to write summary.json, computed from every tick, once the logs are written out.
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// The scenario's name, in --summary's file.
    #[arg(long, value_name = "NAME", default_value = "")]
    scenario_name: String,
    /// The per-tick logs' format: csv, or parquet (each log a directory of parts named after
    /// its CSV file, `trajectory.parquet/` for `trajectory.csv`).
    #[arg(long, value_name = "csv|parquet", default_value = "csv")]
    log_format: lockstep::log::LogFormat,
    /// Log every N-th tick only (ticks 0, N, 2N, ...).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    log_every: u64,
    /// Where to write the adaptive estimates of every robot and tick [default: adaptation.csv
    /// beside --log].
    #[arg(long, value_name = "FILE")]
    adaptation_log: Option<PathBuf>,
    /// Where to write the joins, removals and reassignments [default: membership.csv beside
    /// --log].
    #[arg(long, value_name = "FILE")]
    membership_log: Option<PathBuf>,
    /// Also write link.csv here: which of its leader's shares each follower used at each tick
    /// (the orchestrator asks for it when the link is delayed or lossy).
    #[arg(long, value_name = "FILE")]
    link_log: Option<PathBuf>,
    /// Also write warnings.csv here: where a robot's law begins or stops warning (the
    /// orchestrator asks for it when a robot runs a law that warns, such as `trail`).
    #[arg(long, value_name = "FILE")]
    warnings_log: Option<PathBuf>,
    /// How to wait for samples: block (events) or spin (poll and yield); every process of a
    /// simulation must use the same.
    #[arg(long, default_value = "block")]
    wait: WaitMode,
    /// Robots the simulation holds (ids 0 to N-1): the entries of every measurement frame, as
    /// the orchestrator sized the bus.
    #[arg(long, value_name = "N", default_value_t = bus_types::services::DEFAULT_ROBOTS,
          value_parser = clap::value_parser!(u32).range(1..=bus_types::MAX_ROBOTS as i64))]
    max_robots: u32,
    /// Threads a run of 256 robots or more spreads its robots and log rows over, with the same
    /// logs for any number; 0: one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=1024))]
    threads: u16,
    /// Seconds a robot may take to answer one tick before the run is stopped (0.001 to 86400).
    #[arg(long, value_name = "SECS", default_value = "2", value_parser = parse_seconds)]
    tick_timeout: Duration,
    /// Seconds to wait for every agent's hello before tick 0 (0.001 to 86400).
    #[arg(long, value_name = "SECS", default_value = "30", value_parser = parse_seconds)]
    startup_timeout: Duration,
    /// Start paused: run no tick until the orchestrator sends a tick budget (for --realtime).
    #[arg(long)]
    paced: bool,
    /// Benchmark: time every tick after the warm-up and write the figures (JSON) here.
    #[arg(long, value_name = "FILE")]
    bench_out: Option<PathBuf>,
    /// Benchmark: ticks run before timing starts.
    #[arg(long, value_name = "TICKS", default_value_t = 0)]
    warmup: u64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("plant: error: {e:#}");
            ExitCode::from(bus_types::codes::PlantExit::Failed)
        }
    }
}

fn run(args: &Args) -> anyhow::Result<bus_types::codes::PlantExit> {
    let text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("cannot read {}", args.config.display()))?;
    let config: PlantConfig = toml::from_str(&text)
        .with_context(|| format!("{}: invalid plant configuration", args.config.display()))?;
    plant::parallel::use_threads(args.threads.into()).map_err(anyhow::Error::msg)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the SIGINT/SIGTERM handler")?;
    }
    let settings = driver::Settings {
        wait: args.wait,
        tick_timeout: args.tick_timeout,
        startup_timeout: args.startup_timeout,
        paced: args.paced,
        max_robots: args.max_robots,
    };
    let bench = args.bench_out.as_ref().map(|path| driver::BenchSettings {
        out: path.clone(),
        warmup: args.warmup,
    });
    driver::run(
        &ServiceNames::new(&args.sim),
        &config,
        &lockstep::log::LogPaths {
            trajectory: args.log.clone(),
            adaptation: args
                .adaptation_log
                .clone()
                .unwrap_or_else(|| args.log.with_file_name("adaptation.csv")),
            link: args.link_log.clone(),
            warnings: args.warnings_log.clone(),
            membership: args
                .membership_log
                .clone()
                .unwrap_or_else(|| args.log.with_file_name("membership.csv")),
        },
        lockstep::log::LogOptions {
            format: args.log_format,
            every: args.log_every,
        },
        args.summary
            .as_deref()
            .map(|p| (p, args.scenario_name.as_str())),
        settings,
        bench,
        &stop,
    )
}
