//! `orchestrator sweep EXPERIMENT.toml`: parameter sweeps and Monte Carlo runs on every core.
//!
//! The experiment ([`experiment`]) plans one scenario per run, all checked before anything
//! runs. The runs go to `--jobs` worker threads, each starting the runner (`orchestrator
//! simulate`, or `spawn`) as a child on the run's own directory ([`execute`]); a failed run is
//! recorded and the sweep goes on; a sweep stopped (Ctrl-C, a crash) and started again skips the
//! runs already finished. At the end it writes the results table ([`results`]) and the figures
//! ([`figures`]).
//!
//! The output directory:
//!
//! ```text
//! DIR/experiment.toml        the experiment file, as read
//! DIR/plan.json              every run: its number, directory, runner and axis values
//! DIR/runs/0000/             one per run: scenario.toml, the runner's outputs, run.json
//! DIR/results.csv            one row per run (and results.parquet, the same columns)
//! DIR/figures/               each metric against each axis; a heat map over the first two
//! ```

pub mod execute;
pub mod experiment;
pub mod figures;
pub mod path;
pub mod results;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use bus_types::codes::OrchestratorExit;
use bus_types::text::count;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use execute::{Ended, RunRecord};
use experiment::{Experiment, PlannedRun, Runner};
use results::Results;

/// What a sweep keeps of each run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Keep {
    /// Every file the runner writes.
    All,
    /// `scenario.toml`, `summary.json` and `run.json` only.
    Summaries,
}

/// Flags of `sweep`.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepArgs {
    /// The experiment file (docs/experiments.md).
    #[arg(value_name = "EXPERIMENT.toml")]
    pub experiment: PathBuf,
    /// Output directory [default: sweeps/NAME, NAME the experiment's].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at a time [default: the number of cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub jobs: Option<u16>,
    /// What to keep of each run: all, or summaries (scenario.toml, summary.json, run.json).
    #[arg(long, value_name = "all|summaries", default_value = "all")]
    pub keep: Keep,
    /// Write the plan (every run's scenario.toml, and plan.json) and run nothing: for another
    /// engine to run them (`python -m formation_agent.sweep --ray`), then `sweep` again.
    #[arg(long)]
    pub plan: bool,
    /// Draw no figures.
    #[arg(long)]
    pub no_figures: bool,
    /// A benchmark instead of a sweep: the whole sweep from scratch with each of these --jobs
    /// (e.g. 1,2), --rounds times, interleaved, into DIR/bench/; prints the wall times (median,
    /// min, max), runs per second and the speed-up over the first.
    #[arg(long, value_name = "N,N,...", value_delimiter = ',', value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub bench_jobs: Vec<u16>,
    /// Rounds of --bench-jobs.
    #[arg(long, value_name = "R", default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..=100))]
    pub rounds: u16,
}

/// Flags of the hidden `sweep-run`: one run of a plan, on the node that makes it.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepRunArgs {
    /// The run's directory, holding its scenario.toml; run.json is written there.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// simulate or spawn.
    #[arg(long, value_name = "simulate|spawn", default_value = "simulate")]
    pub runner: String,
    /// The runner's extra flags (plan.json's `flags`).
    #[arg(last = true)]
    pub flags: Vec<String>,
}

/// One run in `plan.json`.
#[derive(Serialize)]
struct PlanEntry {
    run: usize,
    dir: String,
    runner: Runner,
    finished: bool,
    values: toml::Table,
}

/// `plan.json`.
#[derive(Serialize)]
struct PlanFile<'a> {
    name: &'a str,
    flags: Vec<String>,
    runs: Vec<PlanEntry>,
}

/// The directory of run `index` of `n`: `runs/0007` (at least 4 digits, all the same width).
fn run_dir(index: usize, n: usize) -> String {
    let width = n.saturating_sub(1).to_string().len().max(4);
    format!("runs/{index:0width$}")
}

/// `orchestrator sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<OrchestratorExit> {
    let e = Experiment::load(&args.experiment)?;
    let runs = e.plan()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("sweeps").join(&e.name));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::copy(&args.experiment, out.join("experiment.toml"))
        .with_context(|| format!("cannot copy the experiment into {}", out.display()))?;
    if let Some(r) = runs
        .iter()
        .find(|r| r.has_own_agents && e.runner_of(r) == Runner::Simulate)
    {
        return Err(crate::setup::BadInput::in_file(
            &e.file,
            format!("run {}: a robot has its own agent program, which `simulate` cannot call: set [run] runner = \"spawn\" (or leave it to \"auto\")", r.index),
        )
        .into());
    }
    if !args.bench_jobs.is_empty() {
        return bench(&e, &runs, &out, &args.bench_jobs, args.rounds);
    }
    // Every run's directory and scenario; finished runs are kept as they are.
    let dirs: Vec<PathBuf> = runs
        .iter()
        .map(|r| out.join(run_dir(r.index, runs.len())))
        .collect();
    let mut records: Vec<Option<RunRecord>> = Vec::with_capacity(runs.len());
    for (r, dir) in runs.iter().zip(&dirs) {
        let done = execute::finished(dir, &r.scenario_toml);
        if done.is_none() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            std::fs::write(dir.join("scenario.toml"), &r.scenario_toml)
                .with_context(|| format!("cannot write {}", dir.display()))?;
        }
        records.push(done);
    }
    write_plan(&out, &e, &runs, &records)?;
    let before = records.iter().flatten().count();
    if args.plan {
        println!(
            "planned {} in {} ({} finished); run them, then `orchestrator sweep {}` writes the table",
            count(runs.len(), "run"),
            out.display(),
            before,
            args.experiment.display()
        );
        // The last line, for a program that runs the plan (formation_agent.sweep).
        println!("plan: {}", out.join("plan.json").display());
        return Ok(OrchestratorExit::Ok);
    }
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        usize::from,
    );
    let start = Instant::now();
    let interrupts = crate::interrupt::Interrupts::start();
    let records = make(
        &e,
        &runs,
        &dirs,
        records,
        jobs,
        args.keep,
        &interrupts,
        true,
    )?;
    write_plan(&out, &e, &runs, &records)?;
    let summaries: Vec<Option<crate::summary::Summary>> = records
        .iter()
        .zip(&dirs)
        .map(|(r, dir)| {
            r.as_ref()
                .filter(|r| r.ok())
                .map(|_| read_summary(dir))
                .transpose()
        })
        .collect::<anyhow::Result<_>>()?;
    let table = Results::build(&e, &runs, &records, &summaries);
    table.write_csv(&out.join("results.csv"))?;
    table.write_parquet(&out.join("results.parquet"))?;
    let finished = records.iter().flatten().count();
    let failures: Vec<(usize, &RunRecord)> = records
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().filter(|r| !r.ok()).map(|r| (i, r)))
        .collect();
    let interrupted = interrupts.count() > 0;
    if !args.no_figures && finished > 0 {
        let files = figures::draw(&e, &table, &out.join("figures"))?;
        if !files.is_empty() {
            println!(
                "drew {} into {}",
                count(files.len(), "figure"),
                out.join("figures").display()
            );
        }
    }
    println!(
        "sweep {}: {} of {} finished ({} now, in {:.1} s), results in {} and {}",
        e.name,
        finished,
        count(runs.len(), "run"),
        finished - before,
        start.elapsed().as_secs_f64(),
        out.join("results.csv").display(),
        out.join("results.parquet").display()
    );
    for (i, r) in failures.iter().take(5) {
        eprintln!(
            "run {i} failed: {}",
            r.message.as_deref().unwrap_or("(no message)")
        );
    }
    if interrupted {
        eprintln!(
            "interrupted with {} not made; `orchestrator sweep {} --out {}` goes on from there",
            count(runs.len() - finished, "run"),
            args.experiment.display(),
            out.display()
        );
        return Ok(OrchestratorExit::Interrupted);
    }
    if !failures.is_empty() {
        eprintln!(
            "error: {} of {} failed (each one's message is in results.csv, column `message`)",
            failures.len(),
            count(runs.len(), "run")
        );
        return Ok(OrchestratorExit::RunFailed);
    }
    Ok(OrchestratorExit::Ok)
}

/// Makes the runs without a record (`records[i]` is `None`), `jobs` at a time, into `dirs`;
/// returns every run's record (still `None` for those an interruption left unmade). `shown`:
/// the progress bar or lines on stderr.
#[allow(clippy::too_many_arguments)]
fn make(
    e: &Experiment,
    runs: &[PlannedRun],
    dirs: &[PathBuf],
    records: Vec<Option<RunRecord>>,
    jobs: usize,
    keep: Keep,
    interrupts: &crate::interrupt::Interrupts,
    shown: bool,
) -> anyhow::Result<Vec<Option<RunRecord>>> {
    let start = Instant::now();
    let before = records.iter().flatten().count();
    let todo: Vec<usize> = (0..runs.len()).filter(|&i| records[i].is_none()).collect();
    if !todo.is_empty() && shown {
        eprintln!(
            "sweep {}: {} to make ({} finished before), {} at a time, into {}",
            e.name,
            count(todo.len(), "run"),
            before,
            jobs,
            dirs.first()
                .and_then(|d| d.parent())
                .and_then(|d| d.parent())
                .map_or(String::new(), |d| d.display().to_string())
        );
    }
    let records = Mutex::new(records);
    let bar = progress(runs.len(), before, shown);
    let next = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let exe = std::env::current_exe().context("cannot find the orchestrator binary")?;
    let flags = e.run.flags();
    let worker_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs.min(todo.len()) {
            s.spawn(|| loop {
                let stop = || interrupts.count() > 0 || worker_error.lock().unwrap().is_some();
                if stop() {
                    return;
                }
                let Some(&i) = todo.get(next.fetch_add(1, Ordering::SeqCst)) else {
                    return;
                };
                let sim = format!("sweep-{}-{i}", std::process::id());
                let made = execute::run(&exe, &dirs[i], e.runner_of(&runs[i]), &flags, &sim, &stop)
                    .and_then(|ended| match ended {
                        Ended::Interrupted => Ok(None),
                        Ended::Recorded(record) => {
                            if record.ok() && keep == Keep::Summaries {
                                execute::keep_summary_only(&dirs[i]).with_context(|| {
                                    format!("cannot clear {}", dirs[i].display())
                                })?;
                            }
                            execute::write_record(&dirs[i], &record)?;
                            Ok(Some(record))
                        }
                    });
                match made {
                    Ok(Some(record)) => {
                        if !record.ok() {
                            failed.fetch_add(1, Ordering::SeqCst);
                        }
                        records.lock().unwrap()[i] = Some(record);
                        bar.inc(1);
                        bar.set_message(match failed.load(Ordering::SeqCst) {
                            0 => String::new(),
                            n => format!("{n} failed"),
                        });
                        if bar.is_hidden() && shown {
                            report_line(&bar, runs.len(), start);
                        }
                    }
                    Ok(None) => return,
                    Err(err) => {
                        *worker_error.lock().unwrap() = Some(err);
                        return;
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(err) = worker_error.into_inner().unwrap() {
        return Err(err);
    }
    Ok(records.into_inner().unwrap())
}

/// `sweep --bench-jobs`: the whole sweep from scratch with each number of jobs, `rounds` times,
/// interleaved, into `out/bench/`; prints the wall times and the speed-up over the first.
fn bench(
    e: &Experiment,
    runs: &[PlannedRun],
    out: &Path,
    jobs: &[u16],
    rounds: u16,
) -> anyhow::Result<OrchestratorExit> {
    use crate::bench::results::LoadAverage;
    let interrupts = crate::interrupt::Interrupts::start();
    let load_before = LoadAverage::read();
    let mut walls: Vec<Vec<f64>> = vec![Vec::new(); jobs.len()];
    for round in 0..rounds {
        for (j, &n) in jobs.iter().enumerate() {
            let root = out.join("bench").join(format!("jobs-{n}"));
            let _ = std::fs::remove_dir_all(&root);
            let dirs: Vec<PathBuf> = runs
                .iter()
                .map(|r| root.join(run_dir(r.index, runs.len())))
                .collect();
            for (r, dir) in runs.iter().zip(&dirs) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
                std::fs::write(dir.join("scenario.toml"), &r.scenario_toml)
                    .with_context(|| format!("cannot write {}", dir.display()))?;
            }
            let start = Instant::now();
            let records = make(
                e,
                runs,
                &dirs,
                vec![None; runs.len()],
                n.into(),
                Keep::Summaries,
                &interrupts,
                false,
            )?;
            let wall = start.elapsed().as_secs_f64();
            if interrupts.count() > 0 {
                eprintln!("interrupted");
                return Ok(OrchestratorExit::Interrupted);
            }
            let failed = records.iter().flatten().filter(|r| !r.ok()).count();
            eprintln!(
                "round {}/{rounds}, --jobs {n}: {} in {wall:.2} s{}",
                round + 1,
                count(runs.len(), "run"),
                if failed > 0 {
                    format!(" ({failed} failed)")
                } else {
                    String::new()
                }
            );
            walls[j].push(wall);
        }
    }
    let load_after = LoadAverage::read();
    let medians: Vec<f64> = walls.iter().map(|w| experiment::median(w)).collect();
    println!(
        "sweep {}: {} of {} each, {rounds} rounds interleaved (wall time of the runs, from the first start to the last end)\n",
        e.name,
        count(runs.len(), "run"),
        match runs.first().map(|r| e.runner_of(r)) {
            Some(r) => r.to_string(),
            None => "-".into(),
        }
    );
    println!(
        "| --jobs | median s | min s | max s | runs/s | speed-up over --jobs {} |",
        jobs[0]
    );
    println!("|---|---|---|---|---|---|");
    for (j, &n) in jobs.iter().enumerate() {
        let w = &walls[j];
        println!(
            "| {n} | {:.2} | {:.2} | {:.2} | {:.1} | {:.2}x |",
            medians[j],
            w.iter().copied().fold(f64::INFINITY, f64::min),
            w.iter().copied().fold(0.0, f64::max),
            runs.len() as f64 / medians[j],
            medians[0] / medians[j]
        );
    }
    println!(
        "\nload average (1 / 5 / 15 min): {load_before} before, {load_after} after (on {} cores)",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    Ok(OrchestratorExit::Ok)
}

/// `orchestrator sweep-run DIR`: one run, recorded in DIR/run.json (exit 0 once recorded,
/// whatever the run's own exit code; 130 when interrupted).
pub fn run_one(args: &SweepRunArgs) -> anyhow::Result<OrchestratorExit> {
    let runner = match args.runner.as_str() {
        "simulate" => Runner::Simulate,
        "spawn" => Runner::Spawn,
        other => {
            return Err(crate::setup::BadInput::flag(format!(
                "--runner {other}: simulate or spawn"
            ))
            .into())
        }
    };
    let interrupts = crate::interrupt::Interrupts::start();
    let sim = format!("sweep-run-{}", std::process::id());
    let exe = std::env::current_exe().context("cannot find the orchestrator binary")?;
    match execute::run(&exe, &args.dir, runner, &args.flags, &sim, &|| {
        interrupts.count() > 0
    })? {
        Ended::Interrupted => Ok(OrchestratorExit::Interrupted),
        Ended::Recorded(record) => {
            execute::write_record(&args.dir, &record)?;
            Ok(OrchestratorExit::Ok)
        }
    }
}

fn read_summary(dir: &Path) -> anyhow::Result<crate::summary::Summary> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a summary", path.display()))
}

fn write_plan(
    out: &Path,
    e: &Experiment,
    runs: &[PlannedRun],
    records: &[Option<RunRecord>],
) -> anyhow::Result<()> {
    let plan = PlanFile {
        name: &e.name,
        flags: e.run.flags(),
        runs: runs
            .iter()
            .zip(records)
            .map(|(r, rec)| PlanEntry {
                run: r.index,
                dir: run_dir(r.index, runs.len()),
                runner: e.runner_of(r),
                finished: rec.is_some(),
                values: e
                    .axes
                    .iter()
                    .zip(&r.values)
                    .map(|(a, v)| (a.path.clone(), v.clone()))
                    .collect(),
            })
            .collect(),
    };
    let path = out.join("plan.json");
    let tmp = out.join(".plan.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&plan)? + "\n")
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The progress bar (on a terminal, when `shown`), at `done` of `n` runs.
fn progress(n: usize, done: usize, shown: bool) -> ProgressBar {
    let bar = ProgressBar::new(n as u64).with_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} runs  {elapsed} elapsed, {eta} left  {msg}",
        )
        .expect("valid template"),
    );
    bar.set_position(done as u64);
    bar.reset_eta();
    if shown && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(4));
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// Without a terminal: one line at every tenth of the runs.
fn report_line(bar: &ProgressBar, n: usize, start: Instant) {
    let pos = bar.position() as usize;
    let step = n.div_ceil(10).max(1);
    if pos.is_multiple_of(step) || pos == n {
        let eta = bar.eta();
        eprintln!(
            "sweep: {pos}/{n} runs{}, {:.1} s, about {:.0} s left",
            match bar.message() {
                m if m.is_empty() => String::new(),
                m => format!(" ({m})"),
            },
            start.elapsed().as_secs_f64(),
            if pos == n { Duration::ZERO } else { eta }.as_secs_f64()
        );
    }
}
