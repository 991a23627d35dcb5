//! Command-line interface of `orchestrator`.

use clap::{Parser, Subcommand};

use crate::bench::bare::BareAgentArgs;
use crate::bench::uds::UdsAgentArgs;
use crate::bench::BenchArgs;
use crate::command::simulate::SimulateArgs;
use crate::command::spawn::SpawnArgs;
use crate::command::string_stability::StringStabilityArgs;
use crate::command::tool::{AddFollowerArgs, RemoveArgs};

/// Runs the adaptive RBF-network leader-follower formation of the paper, in one process
/// (`simulate`) or as a multi-process co-simulation over iceoryx2 shared memory (`spawn`).
///
/// Exit codes: 0 success, 1 run failed, 2 bad input, 3 simulation name in use,
/// 130 interrupted.
#[derive(Debug, Parser)]
#[command(name = "orchestrator", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The single-process reference run: writes trajectory.csv, summary.json, scenario.toml.
    Simulate(SimulateArgs),
    /// The multi-process co-simulation: one plant process, one agent process per robot,
    /// lockstep over iceoryx2 shared memory; writes the same files as `simulate`.
    Spawn(Box<SpawnArgs>),
    /// Start one more follower in a running simulation; it joins at the next tick boundary and
    /// gets the next free id, which is printed.
    AddFollower(AddFollowerArgs),
    /// Remove a robot from a running simulation at a tick boundary.
    Remove(RemoveArgs),
    /// Draw a run's figures (PNG and SVG) into DIR/plots/ from DIR/trajectory.csv.
    Plot(PlotArgs),
    /// Show the formation in a browser: replay a finished run (DIR) or watch a running
    /// simulation live (--sim NAME); prints the page's URL.
    View(crate::view::ViewArgs),
    /// Run the paper's experiments and write DIR/report.md with their figures and metrics.
    Report(crate::command::report::ReportArgs),
    /// Measure how errors grow from link to link in generated formations; writes
    /// docs/string-stability.md.
    StringStability(StringStabilityArgs),
    /// Parameter sweeps and Monte Carlo runs: every run of an experiment file (axes over any
    /// scenario field, seeds, a generated formation), on every core, into one results table
    /// (results.csv, results.parquet) and figures; started again, it skips finished runs.
    Sweep(crate::sweep::SweepArgs),
    /// One run of a sweep's plan, recorded in DIR/run.json (what a Ray task calls).
    #[command(hide = true)]
    SweepRun(crate::sweep::SweepRunArgs),
    /// Latency and throughput of the lockstep (plant -> N controller processes -> plant) over
    /// iceoryx2, against the bare iceoryx2 lockstep (no maths, no logging), Unix sockets and an
    /// in-process baseline measured in the same run.
    Bench(BenchArgs),
    /// One agent of the Unix-socket baseline (started by `bench`).
    #[command(hide = true)]
    BenchUdsAgent(UdsAgentArgs),
    /// One agent of the bare iceoryx2 lockstep (started by `bench`).
    #[command(hide = true)]
    BenchBareAgent(BareAgentArgs),
}

/// Flags of `plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// A run's output directory (of `simulate` or `spawn`).
    #[arg(value_name = "DIR")]
    pub dir: std::path::PathBuf,
}
