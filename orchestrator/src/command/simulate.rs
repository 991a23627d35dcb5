//! `orchestrator simulate`: the single-process reference run.

use std::path::PathBuf;

use crate::progress::{Pacing, Progress};
use lockstep::TickRows;

use crate::reference_run::{ReferenceRun, RunError};
use crate::run_config::RunConfig;
use crate::setup::{LogFlags, OutDir, ScenarioFlags};
use crate::summary::SummaryBuilder;

/// Flags of `simulate`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimulateArgs {
    /// Scenario and overrides.
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// The logs' format and ticks.
    #[command(flatten)]
    pub log: LogFlags,
    /// Output directory: trajectory.csv (or .parquet), adaptation.csv, summary.json and
    /// scenario.toml.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Pace the ticks to wall-clock time: simulated seconds per wall second (1.0 = real time),
    /// from 0.001 to 1000.
    #[arg(long, value_name = "FACTOR", value_parser = crate::progress::parse_factor)]
    pub realtime: Option<f64>,
    /// Also draw the figures into DIR/plots/ (as `orchestrator plot DIR`).
    #[arg(long)]
    pub plot: bool,
    /// Threads a run of 256 robots or more spreads its robots over (plant and controllers),
    /// with the same logs for any number; 0: one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub threads: u16,
}

impl SimulateArgs {
    /// The run these flags describe, validated.
    pub fn config(&self) -> Result<RunConfig, crate::setup::BadInput> {
        let mut run = RunConfig::new(self.scenario.resolve()?, self.out.clone());
        run.realtime = self.realtime;
        run.log = self.log.options();
        Ok(run)
    }
}

/// A finished (or interrupted) reference run.
pub struct SimulateOutcome {
    /// The summary of what was logged.
    pub summary: crate::summary::Summary,
    /// Whether Ctrl-C ended the run early.
    pub interrupted: bool,
    /// The numerical fault that stopped the run, if one did; the log holds every tick before it.
    pub fault: Option<plant::NumericalFault>,
}

/// Runs the scenario in this process and writes the outputs.
pub fn run(config: &RunConfig) -> anyhow::Result<SimulateOutcome> {
    let scenario = &config.scenario;
    // A robot's own agent process is a program `simulate` cannot call: refuse rather than run
    // another law in its place.
    if let Some(r) = scenario.robots.iter().find(|r| r.agent.is_some()) {
        let command = r
            .agent
            .as_ref()
            .map_or(String::new(), |a| a.command.join(" "));
        let whose = match scenario.group_of(r.id) {
            Some((i, g)) if g.agent.is_some() => format!("its group's (groups[{i}]) own process"),
            _ => "its own process".to_string(),
        };
        return Err(crate::setup::BadInput::flag(format!(
            "robot {} is controlled by {whose} (`{command}`); `simulate` runs the built-in laws only: run this scenario with `spawn`",
            r.id
        ))
        .into());
    }
    let out = OutDir::create(&config.out)?;
    out.write_scenario(scenario)?;
    let mut log = out.logs(!scenario.link.is_perfect(), scenario.may_warn(), config.log)?;
    let mut summary = SummaryBuilder::default();
    let mut run = ReferenceRun::new(scenario);
    let mut rows = TickRows::default();
    let interrupts = crate::interrupt::Interrupts::start();
    let progress = Progress::new(scenario.last_tick(), scenario.step);
    let pacing = config.realtime.map(|f| Pacing::new(f, scenario.step));
    let mut fault = None;
    // A failed write ends the run like a fault: the logs are then cut back to whole ticks.
    let mut failed = None;
    loop {
        if interrupts.count() > 0 {
            break;
        }
        if let Some(p) = &pacing {
            // In slices: a slow pace may wait long for a tick, and Ctrl-C must not.
            if !bus_types::time::sleep_unless(p.until(run.tick()), || interrupts.count() > 0) {
                break;
            }
        }
        rows.clear();
        let more = match run.step_logged(&mut rows) {
            Ok(more) => more,
            Err(RunError::Numerical(f)) => {
                fault = Some(f);
                break;
            }
            Err(e) => return Err(e.into()),
        };
        rows.trajectory.iter().for_each(|row| summary.push(row));
        // A large tick's rows are formatted on the plant's threads (plant::parallel).
        let pushed = log
            .push_rows(rows.as_slice())
            .and_then(|()| log.push_warnings(&rows.warnings));
        if let Err(e) = pushed {
            failed = Some(e);
            break;
        }
        if run.tick().is_multiple_of(64) {
            progress.update(run.tick(), scenario.robots.len());
        }
        if !more {
            break;
        }
    }
    progress.finish();
    // Its errors name the file; the files are closed before they are cut.
    let written = match failed {
        Some(e) => {
            drop(log);
            Err(e)
        }
        None => log.finish(),
    };
    if let Err(e) = written {
        anyhow::bail!("{e}; {}", crate::repair::keep_whole_ticks(&config.out));
    }
    let summary = summary.finish(&scenario.name);
    out.write_summary(&summary)?;
    Ok(SimulateOutcome {
        summary,
        interrupted: interrupts.count() > 0,
        fault,
    })
}
