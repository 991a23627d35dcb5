//! `orchestrator simulate`: the single-process reference run.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::Context as _;
use plant::log::TrajectoryWriter;

use crate::reference_run::ReferenceRun;
use crate::setup::{OutDir, ScenarioFlags};
use crate::summary::SummaryBuilder;

/// Flags of `simulate`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimulateArgs {
    /// Scenario and overrides.
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Output directory: trajectory.csv, summary.json and scenario.toml are written there.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

/// Runs the scenario in this process and writes the outputs; returns the summary.
pub fn run(args: &SimulateArgs) -> anyhow::Result<crate::summary::Summary> {
    let scenario = args.scenario.resolve()?;
    let out = OutDir::create(&args.out)?;
    out.write_scenario(&scenario)?;
    let path = out.trajectory();
    let file = File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut log = TrajectoryWriter::new(BufWriter::new(file))?;
    let mut summary = SummaryBuilder::default();
    let mut run = ReferenceRun::new(&scenario);
    let mut rows = Vec::new();
    loop {
        rows.clear();
        let more = run.step(&mut rows)?;
        for row in &rows {
            log.push(row)?;
            summary.push(row);
        }
        if !more {
            break;
        }
    }
    log.finish()
        .with_context(|| format!("cannot write {}", path.display()))?;
    let summary = summary.finish(&scenario.name);
    out.write_summary(&summary)?;
    Ok(summary)
}
