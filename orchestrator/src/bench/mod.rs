//! `orchestrator bench`: latency and throughput of the whole lockstep (plant -> N controller
//! processes -> plant, the paper's controllers), against baselines measured in the same run.
//!
//! Transports: `iceoryx2` (the product), `bare` (the same iceoryx2 lockstep with no maths and no
//! logging: what the transport alone costs), `uds` (the same lockstep over Unix domain sockets)
//! and `in-process` (everything in one process, no IPC: the floor); opt-in, `zenoh-1` and
//! `zenoh-all`: the iceoryx2 lockstep with the last robot's, or every robot's, agent on "another
//! host" over zenoh on loopback (a `formation-host serve` daemon this bench starts;
//! docs/hosts.md). For N = 3 the paper's
//! `wedge-s-curve`; for other N the generated `wedge` on the same reference.
//!
//! This module holds the flags and the loop over the configurations; [`Transport`] names a row
//! (`transport.rs`), `runs.rs` runs the stack's rows and `results.rs` sums them up and prints
//! them.

pub mod bare;
pub mod results;
mod runs;
mod transport;
pub mod uds;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::wait::{Placement, WaitMode, WaitPolicy};
use bus_types::BenchReport;
use scenario::formation::{generate, Shape};
use scenario::Scenario;

use crate::cosim::children::current_cpu;
use crate::interrupt::Interrupts;
use crate::setup::DEFAULT_SPACING;

pub use results::{
    short_answer, stack_overhead, table, BenchFile, BenchResult, LoadAverage, Machine, ShortAnswer,
};
pub use transport::Transport;

use results::summarize;
use runs::{bench_daemon, iceoryx2, iceoryx2_viewed, in_process, with_affinity};

/// Flags of `bench`.
#[derive(Clone, Debug, clap::Args)]
pub struct BenchArgs {
    /// The iceoryx2 rows' robots run K to an agent process (`spawn --robots-per-agent`; the
    /// other transports run one process per robot).
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=bus_types::MAX_ROBOTS as i64))]
    pub robots_per_agent: u32,
    /// Robot counts to measure, 1 to 10,000 each (a co-simulation's limit).
    #[arg(long, value_name = "N,N", value_delimiter = ',', default_values_t = [1, 3, 8, 16, 32],
          value_parser = clap::value_parser!(u32).range(1..=bus_types::MAX_ROBOTS as i64))]
    pub robots: Vec<u32>,
    /// Timed ticks per run (after the warm-up), 1 to 1e9.
    #[arg(long, value_name = "N", default_value_t = 3000,
          value_parser = clap::value_parser!(u64).range(1..=MAX_BENCH_TICKS))]
    pub ticks: u64,
    /// Warm-up ticks per run, run but not timed, at most 1e9.
    #[arg(long, value_name = "N", default_value_t = 300,
          value_parser = clap::value_parser!(u64).range(..=MAX_BENCH_TICKS))]
    pub warmup: u64,
    /// Wait policies to measure (in-process has none).
    #[arg(long, value_name = "block,spin,auto", value_delimiter = ',', default_values = ["block", "spin", "auto"])]
    pub wait: Vec<String>,
    /// Transports to measure (`bare`: the iceoryx2 lockstep without maths or logging;
    /// `python-1`, `python-all`: the iceoryx2 lockstep with the last robot, or every robot, run
    /// by the Python paper agent of `python/`, which --python must have installed).
    /// `zenoh-1`, `zenoh-all`: the iceoryx2 lockstep with the last robot's, or every robot's,
    /// agent on another host over zenoh on loopback (needs `formation-host`, built by
    /// `cargo build --release -p formation-hosts`).
    #[arg(long, value_name = "iceoryx2,bare,uds,in-process,python-1,python-all,zenoh-1,zenoh-all", value_delimiter = ',', default_values = TRANSPORTS)]
    pub transport: Vec<String>,
    /// The Python interpreter of the python-1 and python-all rows (one with `pip install
    /// ./python` done), looked up in PATH.
    #[arg(long, value_name = "PYTHON", default_value = "python3")]
    pub python: String,
    /// Runs per configuration, 1 to 1000; every figure reported is the median over them.
    #[arg(long, value_name = "R", default_value_t = 3,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: u32,
    /// Also write the results as JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Keep every run's directory (logs of each transport) under DIR instead of deleting it.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Also run each iceoryx2 configuration with the live view attached (`spawn --view` and a
    /// client reading its event stream), interleaved with the runs without it: rows
    /// `iceoryx2+view`.
    #[arg(long)]
    pub view: bool,
}

/// Most ticks `--ticks` and `--warmup` may ask for (two weeks of the paper's 1 ms step).
pub const MAX_BENCH_TICKS: u64 = 1_000_000_000;

/// The transports `bench` measures by default, in order.
pub const TRANSPORTS: [&str; 4] = [
    Transport::Iceoryx2.name(),
    Transport::Bare.name(),
    Transport::Uds.name(),
    Transport::InProcess.name(),
];

/// The transports with Python agents (opt-in: they need the `python/` package installed).
pub const PYTHON_TRANSPORTS: [&str; 2] = [Transport::Python1.name(), Transport::PythonAll.name()];

/// The transports with agents on another host over zenoh (opt-in: they need `formation-host`).
pub const ZENOH_TRANSPORTS: [&str; 2] = [Transport::Zenoh1.name(), Transport::ZenohAll.name()];

/// The scenario of an N-robot benchmark, `warmup + ticks` ticks long.
fn scenario_for(n: u32, ticks: u64, warmup: u64) -> anyhow::Result<Scenario> {
    let base = Scenario::load("wedge-s-curve")?;
    let mut s = if n == 3 {
        base
    } else {
        generate(&base, Shape::Wedge, n, DEFAULT_SPACING).resolved()
    };
    s.duration = (warmup + ticks - 1) as f64 * s.step;
    s.validate()
        .map_err(|e| anyhow!("benchmark scenario: {e}"))?;
    Ok(s)
}

/// What every run of one `bench` shares.
struct Bench<'a> {
    args: &'a BenchArgs,
    /// Where the runs' directories go.
    work: PathBuf,
    /// This program, whose hidden subcommands are the baselines' agents.
    exe: PathBuf,
    /// Cores available, for the resolution of the wait policies.
    cores: usize,
    interrupts: Interrupts,
    /// The name of the zenoh rows' other host.
    host: String,
    /// The `formation-host serve` daemon of the zenoh rows, with its endpoint and pairings.
    daemon: Option<(crate::cosim::children::ChildProcess, String, PathBuf)>,
}

/// One configuration: a transport and a wait policy at N robots.
struct Config<'a> {
    n: u32,
    scenario: &'a Scenario,
    scenario_file: &'a Path,
    transport: Transport,
    /// The `--wait` value (`-` for in-process).
    wait_name: &'a str,
    /// The policy and the mode it resolves to; `None` for in-process.
    wait: Option<(WaitPolicy, WaitMode)>,
}

/// Runs every configuration; prints a Markdown table; writes the JSON.
pub fn run(args: &BenchArgs) -> anyhow::Result<BenchFile> {
    let transports: Vec<Transport> = args
        .transport
        .iter()
        .map(|t| t.parse())
        .collect::<Result<_, _>>()?;
    let policies: Vec<(String, WaitPolicy)> = args
        .wait
        .iter()
        .map(|w| {
            w.parse::<WaitPolicy>()
                .map(|p| (w.clone(), p))
                .map_err(|e| anyhow!(e))
        })
        .collect::<Result<_, _>>()?;
    let work = args.keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("formation-bench-{}", std::process::id()))
    });
    std::fs::create_dir_all(&work).with_context(|| format!("cannot create {}", work.display()))?;
    let exe = std::env::current_exe()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut results = Vec::new();
    let load_before = LoadAverage::read();
    let started = Instant::now();
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let interrupts = Interrupts::start();
    // One daemon for every zenoh row: the other host, on loopback.
    let host = format!("bench{}", std::process::id());
    let daemon = match transports.iter().any(|t| t.is_zenoh()) {
        true => Some(bench_daemon(&host, &work)?),
        false => None,
    };
    let bench = Bench {
        args,
        work,
        exe,
        cores,
        interrupts,
        host,
        daemon,
    };
    for &n in &args.robots {
        let scenario = scenario_for(n, args.ticks, args.warmup)?;
        let scenario_file = bench.work.join(format!("scenario-{n}.toml"));
        std::fs::write(&scenario_file, scenario.to_toml())
            .with_context(|| format!("cannot write {}", scenario_file.display()))?;
        for &transport in &transports {
            let waits: Vec<(&str, Option<WaitPolicy>)> = if transport.waits() {
                policies
                    .iter()
                    .map(|(s, p)| (s.as_str(), Some(*p)))
                    .collect()
            } else {
                vec![("-", None)]
            };
            for (wait_name, policy) in waits {
                let config = Config {
                    n,
                    scenario: &scenario,
                    scenario_file: &scenario_file,
                    transport,
                    wait_name,
                    wait: policy.map(|p| (p, bench.mode(transport, p, &scenario, n))),
                };
                let mode = config.wait.map(|(_, m)| m);
                let mut reports = Vec::new();
                let mut viewed = Vec::new();
                for r in 0..args.repeat {
                    if bench.interrupts.count() > 0 {
                        let _ = std::fs::remove_dir_all(&bench.work);
                        return Err(anyhow!("interrupted; no results written"));
                    }
                    if tty {
                        eprint!(
                            "\rbench: {transport:<10} {wait_name:<5} N = {n:<3} run {}/{}  ({:.0} s)   ",
                            r + 1,
                            args.repeat,
                            started.elapsed().as_secs_f64()
                        );
                    }
                    reports.push(bench.measure(&config, r, &mut viewed)?);
                }
                results.push(summarize(
                    transport.name(),
                    wait_name,
                    mode,
                    n,
                    &scenario,
                    &reports,
                ));
                if !viewed.is_empty() {
                    results.push(summarize(
                        "iceoryx2+view",
                        wait_name,
                        mode,
                        n,
                        &scenario,
                        &viewed,
                    ));
                }
            }
        }
    }
    eprintln!(
        "{}bench: {} configurations in {:.0} s{:30}",
        if tty { "\r" } else { "" },
        results.len(),
        started.elapsed().as_secs_f64(),
        ""
    );
    if args.keep.is_none() {
        let _ = std::fs::remove_dir_all(&bench.work);
    }
    if let Some((mut d, _, _)) = bench.daemon {
        d.shutdown(Duration::from_secs(6));
    }
    let load_after = LoadAverage::read();
    let file = BenchFile {
        machine: Machine::read(),
        load_before,
        load_after,
        short_answer: short_answer(&results),
        results,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&file)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(file)
}

impl Bench<'_> {
    /// The wait mode `policy` resolves to in a run of `transport` with `n` robots, as `spawn`
    /// resolves it: it counts the processes on this host (for a zenoh row, the bridge's among
    /// them and the other host's robots not).
    fn mode(
        &self,
        transport: Transport,
        policy: WaitPolicy,
        scenario: &Scenario,
        n: u32,
    ) -> WaitMode {
        if transport.is_zenoh() {
            let spec = transport.remote_robots(scenario, &self.host);
            let here = n as usize - spec.hosts[&self.host].len();
            policy.resolve(here + 2, self.cores)
        } else {
            // The agent processes: robots `--robots-per-agent` to a process on the iceoryx2
            // rows, as `spawn` counts them.
            let agents = match transport {
                Transport::Iceoryx2 => n.div_ceil(self.args.robots_per_agent.max(1)),
                _ => n,
            };
            policy.resolve(agents as usize + 1, self.cores)
        }
    }

    /// Run `r` of configuration `c`, in a directory of its own (kept with `--keep`). With
    /// `--view`, an iceoryx2 run is preceded by one with the view attached, whose report goes
    /// to `viewed`.
    fn measure(
        &self,
        c: &Config,
        r: u32,
        viewed: &mut Vec<BenchReport>,
    ) -> anyhow::Result<BenchReport> {
        let (args, warmup) = (self.args, self.args.warmup);
        let (transport, wait_name, n, scenario) = (c.transport, c.wait_name, c.n, c.scenario);
        let dir = self.work.join(format!("{transport}-{wait_name}-{n}-{r}"));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let report = match (transport, c.wait) {
            (Transport::InProcess, _) => in_process(scenario, warmup, &dir)?,
            (_, None) => unreachable!("every transport but in-process has a wait"),
            (Transport::Iceoryx2, Some((wait, _))) => {
                if args.view {
                    let dir = self
                        .work
                        .join(format!("{transport}+view-{wait_name}-{n}-{r}"));
                    std::fs::create_dir_all(&dir)
                        .with_context(|| format!("cannot create {}", dir.display()))?;
                    viewed.push(iceoryx2_viewed(scenario, wait, warmup, &dir)?);
                    if args.keep.is_none() {
                        let _ = std::fs::remove_dir_all(&dir);
                    }
                }
                iceoryx2(
                    scenario,
                    wait,
                    warmup,
                    &dir,
                    Default::default(),
                    args.robots_per_agent,
                )?
            }
            (Transport::Zenoh1 | Transport::ZenohAll, Some((wait, _))) => {
                let mut spec = transport.remote_robots(scenario, &self.host);
                spec.zenoh_connect = self.daemon.as_ref().map(|(_, e, _)| e.clone());
                spec.pairings = self.daemon.as_ref().map(|(_, _, p)| p.clone());
                iceoryx2(scenario, wait, warmup, &dir, spec, 1)?
            }
            (Transport::Python1 | Transport::PythonAll, Some((wait, _))) => iceoryx2(
                &transport.with_python_agents(scenario, &args.python),
                wait,
                warmup,
                &dir,
                Default::default(),
                1,
            )?,
            (Transport::Uds | Transport::Bare, Some((_, m))) => {
                // The placement spawn gives the iceoryx2 row.
                let cpu = match Placement::of(m, n as usize + 1) {
                    Placement::OneCore => Some(current_cpu()),
                    Placement::Spread => None,
                };
                with_affinity(cpu, || match transport {
                    Transport::Uds => uds::run(
                        scenario,
                        c.scenario_file,
                        &dir,
                        m,
                        cpu,
                        warmup,
                        &self.exe,
                        &self.interrupts,
                    ),
                    _ => bare::run(scenario, m, cpu, warmup, &self.exe, &self.interrupts),
                })?
            }
        };
        if args.keep.is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
        Ok(report)
    }
}
