//! `orchestrator bench`: latency and throughput of the whole lockstep (plant -> N controller
//! processes -> plant, the paper's controllers), against baselines measured in the same run.
//!
//! Transports: `iceoryx2` (the product), `bare` (the same iceoryx2 lockstep with no maths and no
//! logging: what the transport alone costs), `uds` (the same lockstep over Unix domain sockets)
//! and `in-process` (everything in one process, no IPC: the floor); opt-in, `zenoh-1` and
//! `zenoh-all`: the iceoryx2 lockstep with the last robot's, or every robot's, agent on "another
//! host" over zenoh on loopback (a `formation-host serve` daemon this bench starts; README,
//! "Robots on other hosts"). For N = 3 the paper's
//! `wedge-s-curve`; for other N the generated `wedge` on the same reference.

pub mod bare;
pub mod uds;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::wait::{Placement, WaitMode, WaitPolicy};
use bus_types::BenchReport;
use lockstep::bench::cpu_time_ns;
use scenario::formation::{generate, Shape};
use scenario::Scenario;
use serde::Serialize;

use crate::command::spawn;
use crate::cosim::children::current_cpu;
use crate::reference_run::ReferenceRun;
use crate::run_config::{own_bin_dir, BenchOutput, RunConfig, SpawnConfig};
use crate::setup::DEFAULT_SPACING;

/// Flags of `bench`.
#[derive(Clone, Debug, clap::Args)]
pub struct BenchArgs {
    /// Robot counts to measure, 1 to 64 each (a co-simulation's limit).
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
pub const TRANSPORTS: [&str; 4] = ["iceoryx2", "bare", "uds", "in-process"];

/// The transports with Python agents (opt-in: they need the `python/` package installed).
pub const PYTHON_TRANSPORTS: [&str; 2] = ["python-1", "python-all"];

/// The transports with agents on another host over zenoh (opt-in: they need `formation-host`).
pub const ZENOH_TRANSPORTS: [&str; 2] = ["zenoh-1", "zenoh-all"];

/// The robots of `scenario` that `zenoh-1` (the last) or `zenoh-all` (every one) runs on the
/// bench's other host, named `host`.
fn remote_robots(
    scenario: &Scenario,
    transport: &str,
    host: &str,
) -> crate::cosim::remote::RemoteSpec {
    let last = scenario.robots.iter().map(|r| r.id).max();
    let ids: Vec<u32> = scenario
        .robots
        .iter()
        .map(|r| r.id)
        .filter(|id| transport == "zenoh-all" || Some(*id) == last)
        .collect();
    crate::cosim::remote::RemoteSpec {
        hosts: [(host.to_string(), ids)].into_iter().collect(),
        ..Default::default()
    }
}

/// A `formation-host serve` daemon on a free loopback port, paired with this bench through a
/// pairing of its own in `work/pairings` (mutual TLS and access control, as every run), for
/// the zenoh rows; stopped when dropped. Returns it with its endpoint and the pairings.
fn bench_daemon(
    host: &str,
    work: &std::path::Path,
) -> anyhow::Result<(crate::cosim::children::ChildProcess, String, PathBuf)> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .context("cannot find a free loopback port")?
        .port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let bin = crate::cosim::remote::bridge_binary(&own_bin_dir()?);
    if !bin.exists() {
        return Err(anyhow!(
            "{} is missing: the zenoh rows need it (cargo build --release -p formation-hosts)",
            bin.display()
        ));
    }
    let pairings = work.join("pairings");
    let _ = std::fs::remove_dir_all(&pairings);
    let paired = std::process::Command::new(&bin)
        .args(["pair", "--host", host, "--pairings"])
        .arg(&pairings)
        .output()
        .with_context(|| format!("cannot run {}", bin.display()))?;
    if !paired.status.success() {
        return Err(anyhow!(
            "{} pair: {}",
            bin.display(),
            String::from_utf8_lossy(&paired.stderr)
        ));
    }
    let mut cmd = std::process::Command::new(bin);
    cmd.args(["serve", "--name", host, "--listen", &endpoint, "--pairings"])
        .arg(&pairings)
        .stderr(std::process::Stdio::null());
    let child = crate::cosim::children::ChildProcess::spawn(
        crate::cosim::children::Role::Bridge,
        cmd,
        None,
    )?;
    Ok((child, endpoint, pairings))
}

/// `scenario` with the last robot (`python-1`) or every robot (`python-all`) run by the Python
/// paper agent of `python`.
fn with_python_agents(scenario: &Scenario, transport: &str, python: &str) -> Scenario {
    let mut s = scenario.clone();
    let last = s.robots.iter().map(|r| r.id).max();
    for r in &mut s.robots {
        if transport == "python-all" || Some(r.id) == last {
            r.agent = Some(scenario::AgentCommand {
                command: vec![python.into(), "-m".into(), "formation_agent.paper".into()],
                program: None,
                env: Default::default(),
            });
        }
    }
    s
}

/// One configuration's figures (medians over the repeats).
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// `iceoryx2`, `bare`, `uds` or `in-process`.
    pub transport: String,
    /// The `--wait` policy (`-` for in-process).
    pub wait: String,
    /// The wait mode the policy resolved to.
    pub mode: String,
    /// Robots (agent processes).
    pub robots: u32,
    /// Timed ticks per run.
    pub ticks: u64,
    /// Warm-up ticks per run, excluded from every figure.
    pub warmup_ticks: u64,
    /// Runs the medians are taken over.
    pub repeats: u32,
    /// Per-tick latency percentiles and maximum, in µs.
    pub p50_us: f64,
    /// 90th percentile, µs.
    pub p90_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
    /// Ticks per wall second.
    pub ticks_per_s: f64,
    /// Samples (frames, shares, commands) sent per wall second: `(1 + 2 N)` per tick.
    pub samples_per_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
    /// CPU seconds of all processes together per tick.
    pub cpu_s_per_tick: f64,
}

/// What the bench writes with `--json`.
#[derive(Debug, Clone, Serialize)]
pub struct BenchFile {
    /// The machine and build measured.
    pub machine: Machine,
    /// One result per configuration.
    pub results: Vec<BenchResult>,
}

/// The machine and build a benchmark ran on.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// CPU model name.
    pub cpu_model: String,
    /// Cores available to the process.
    pub cores: usize,
    /// Kernel release.
    pub kernel: String,
    /// Git commit of the source, or `unknown`.
    pub git_commit: String,
}

impl Machine {
    /// Reads the machine record.
    pub fn read() -> Self {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu_model = cpuinfo
            .lines()
            .find_map(|l| {
                l.strip_prefix("model name")
                    .and_then(|r| r.split(':').nth(1))
            })
            .map_or("unknown".to_string(), |s| s.trim().to_string());
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map_or("unknown".to_string(), |s| s.trim().to_string());
        let git_commit = std::process::Command::new("git")
            .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map_or("unknown".to_string(), |o| {
                String::from_utf8_lossy(&o.stdout).trim().to_string()
            });
        Self {
            cpu_model,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            kernel,
            git_commit,
        }
    }
}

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

/// Runs every configuration; prints a Markdown table; writes the JSON.
pub fn run(args: &BenchArgs) -> anyhow::Result<BenchFile> {
    for t in &args.transport {
        if !TRANSPORTS.contains(&t.as_str())
            && !PYTHON_TRANSPORTS.contains(&t.as_str())
            && !ZENOH_TRANSPORTS.contains(&t.as_str())
        {
            return Err(anyhow!(
                "unknown transport `{t}` (known: {}, {}, {})",
                TRANSPORTS.join(", "),
                PYTHON_TRANSPORTS.join(", "),
                ZENOH_TRANSPORTS.join(", ")
            ));
        }
    }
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
    let started = Instant::now();
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let interrupts = crate::interrupt::Interrupts::start();
    // One daemon for every zenoh row: the other host, on loopback.
    let host = format!("bench{}", std::process::id());
    let daemon = match args
        .transport
        .iter()
        .any(|t| ZENOH_TRANSPORTS.contains(&t.as_str()))
    {
        true => Some(bench_daemon(&host, &work)?),
        false => None,
    };
    for &n in &args.robots {
        let scenario = scenario_for(n, args.ticks, args.warmup)?;
        let scenario_file = work.join(format!("scenario-{n}.toml"));
        std::fs::write(&scenario_file, scenario.to_toml())
            .with_context(|| format!("cannot write {}", scenario_file.display()))?;
        for transport in &args.transport {
            let waits: Vec<(String, Option<WaitPolicy>)> = if transport == "in-process" {
                vec![("-".to_string(), None)]
            } else {
                policies
                    .iter()
                    .map(|(s, p)| (s.clone(), Some(*p)))
                    .collect()
            };
            for (wait_name, policy) in waits {
                let mode = policy.map(|p| p.resolve(n as usize + 1, cores));
                // What spawn resolves a zenoh row's policy to: it counts the processes here.
                let mode = match (transport.as_str(), policy) {
                    (t, Some(p)) if ZENOH_TRANSPORTS.contains(&t) => {
                        let spec = remote_robots(&scenario, t, &host);
                        let here = n as usize - spec.hosts[&host].len();
                        Some(p.resolve(here + 2, cores))
                    }
                    _ => mode,
                };
                let mut reports = Vec::new();
                let mut viewed = Vec::new();
                for r in 0..args.repeat {
                    if interrupts.count() > 0 {
                        let _ = std::fs::remove_dir_all(&work);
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
                    let dir = work.join(format!("{transport}-{wait_name}-{n}-{r}"));
                    std::fs::create_dir_all(&dir)
                        .with_context(|| format!("cannot create {}", dir.display()))?;
                    let report = match (transport.as_str(), mode) {
                        ("in-process", _) => in_process(&scenario, args.warmup, &dir)?,
                        ("iceoryx2", Some(_)) => {
                            let wait = policy.expect("a transport with a wait");
                            if args.view {
                                let dir =
                                    work.join(format!("{transport}+view-{wait_name}-{n}-{r}"));
                                std::fs::create_dir_all(&dir)
                                    .with_context(|| format!("cannot create {}", dir.display()))?;
                                viewed.push(iceoryx2_viewed(&scenario, wait, args.warmup, &dir)?);
                                if args.keep.is_none() {
                                    let _ = std::fs::remove_dir_all(&dir);
                                }
                            }
                            iceoryx2(&scenario, wait, args.warmup, &dir, Default::default())?
                        }
                        (t @ ("zenoh-1" | "zenoh-all"), Some(_)) => {
                            let mut spec = remote_robots(&scenario, t, &host);
                            spec.zenoh_connect = daemon.as_ref().map(|(_, e, _)| e.clone());
                            spec.pairings = daemon.as_ref().map(|(_, _, p)| p.clone());
                            iceoryx2(
                                &scenario,
                                policy.expect("a transport with a wait"),
                                args.warmup,
                                &dir,
                                spec,
                            )?
                        }
                        (t @ ("python-1" | "python-all"), Some(_)) => iceoryx2(
                            &with_python_agents(&scenario, t, &args.python),
                            policy.expect("a transport with a wait"),
                            args.warmup,
                            &dir,
                            Default::default(),
                        )?,
                        (t @ ("uds" | "bare"), Some(m)) => {
                            // The placement spawn gives the iceoryx2 row.
                            let cpu = match Placement::of(m, n as usize + 1) {
                                Placement::OneCore => Some(current_cpu()),
                                Placement::Spread => None,
                            };
                            with_affinity(cpu, || match t {
                                "uds" => uds::run(
                                    &scenario,
                                    &scenario_file,
                                    &dir,
                                    m,
                                    cpu,
                                    args.warmup,
                                    &exe,
                                    &interrupts,
                                ),
                                _ => bare::run(&scenario, m, cpu, args.warmup, &exe, &interrupts),
                            })?
                        }
                        _ => unreachable!("transports are checked above"),
                    };
                    if args.keep.is_none() {
                        let _ = std::fs::remove_dir_all(&dir);
                    }
                    reports.push(report);
                }
                results.push(summarize(
                    transport, &wait_name, mode, n, &scenario, &reports,
                ));
                if !viewed.is_empty() {
                    results.push(summarize(
                        "iceoryx2+view",
                        &wait_name,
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
        let _ = std::fs::remove_dir_all(&work);
    }
    if let Some((mut d, _, _)) = daemon {
        d.shutdown(Duration::from_secs(6));
    }
    let file = BenchFile {
        machine: Machine::read(),
        results,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&file)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(file)
}

/// [`iceoryx2`] with the live view attached (`spawn --view`) and a client reading its event
/// stream all along, as a browser would.
fn iceoryx2_viewed(
    scenario: &Scenario,
    wait: WaitPolicy,
    warmup: u64,
    dir: &Path,
) -> anyhow::Result<BenchReport> {
    // A free port, taken for the view (a port freed here is taken again at once by nobody else
    // but a race with another program).
    let addr = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let reader = {
        let stop = stop.clone();
        std::thread::spawn(move || read_stream(addr, &stop))
    };
    let report = iceoryx2_with(scenario, wait, warmup, dir, Some(addr), Default::default());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let events = reader.join().unwrap_or(0);
    if report.is_ok() && events == 0 {
        return Err(anyhow!(
            "the view attached to the benchmarked run sent no frame"
        ));
    }
    report
}

/// Reads the view's `/api/stream` at `addr` until `stop`; returns the events read. A bench
/// client only: it sends one fixed request and counts `data:` lines, it parses no HTTP.
fn read_stream(addr: std::net::SocketAddr, stop: &std::sync::atomic::AtomicBool) -> u64 {
    use std::io::{Read as _, Write as _};
    use std::sync::atomic::Ordering;
    let mut stream = loop {
        if stop.load(Ordering::Relaxed) {
            return 0;
        }
        match std::net::TcpStream::connect(addr) {
            Ok(s) => break s,
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let _ = stream.set_read_timeout(Some(Duration::from_millis(50)));
    if stream
        .write_all(b"GET /api/stream HTTP/1.1\r\nHost: bench\r\nAccept: text/event-stream\r\n\r\n")
        .is_err()
    {
        return 0;
    }
    let (mut events, mut buf) = (0, vec![0u8; 1 << 16]);
    while !stop.load(Ordering::Relaxed) {
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => events += buf[..n].windows(5).filter(|w| w == b"data:").count() as u64,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
    }
    events
}

/// The iceoryx2 lockstep through the real `spawn` path, timed by the plant.
fn iceoryx2(
    scenario: &Scenario,
    wait: WaitPolicy,
    warmup: u64,
    dir: &Path,
    remote: crate::cosim::remote::RemoteSpec,
) -> anyhow::Result<BenchReport> {
    iceoryx2_with(scenario, wait, warmup, dir, None, remote)
}

/// [`iceoryx2`], with the live view on `view` if given.
fn iceoryx2_with(
    scenario: &Scenario,
    wait: WaitPolicy,
    warmup: u64,
    dir: &Path,
    view: Option<std::net::SocketAddr>,
    remote: crate::cosim::remote::RemoteSpec,
) -> anyhow::Result<BenchReport> {
    let report_file = dir.join("bench.json");
    let run = RunConfig::new(scenario.clone(), dir.to_path_buf());
    let config = SpawnConfig {
        wait,
        tick_timeout: Duration::from_secs(10),
        bench: Some(BenchOutput {
            report: report_file.clone(),
            warmup,
        }),
        quiet: true,
        view,
        remote,
        ..SpawnConfig::new(run, format!("bench-{}", std::process::id()), own_bin_dir()?)
    };
    let outcome = spawn::run(&config)?;
    if outcome.code != bus_types::codes::OrchestratorExit::Ok {
        return Err(anyhow!("the benchmarked run failed: {}", outcome.message));
    }
    let text = std::fs::read_to_string(&report_file)
        .with_context(|| format!("the plant wrote no report to {}", report_file.display()))?;
    Ok(serde_json::from_str(&text)?)
}

/// Everything in this process: the floor. Timed from the measurements to the last controller's
/// voltages, the span the plant times in the co-simulation.
fn in_process(scenario: &Scenario, warmup: u64, dir: &Path) -> anyhow::Result<BenchReport> {
    let mut run = ReferenceRun::new(scenario);
    let mut log = crate::setup::OutDir::create(dir)?.run_log(false, false)?;
    let mut latency = lockstep::bench::latency_histogram();
    let mut rows = lockstep::TickRows::default();
    let me = std::process::id();
    let mut started = None;
    loop {
        let k = run.tick();
        if k == warmup {
            started = Some((Instant::now(), cpu_time_ns(me).unwrap_or(0)));
        }
        rows.clear();
        run.measure()?;
        let t0 = Instant::now();
        run.control()?;
        if k >= warmup {
            latency.saturating_record((t0.elapsed().as_nanos() as u64).max(1));
        }
        let more = run.finish(&mut rows)?;
        for (r, n, _) in rows.iter() {
            log.push(r, n, None)?;
        }
        if !more {
            break;
        }
    }
    let ticks = run.tick() + 1 - warmup;
    let (wall_s, cpu_s) = started.map_or((0.0, 0.0), |(t0, c0)| {
        (
            t0.elapsed().as_secs_f64(),
            cpu_time_ns(me).unwrap_or(0).saturating_sub(c0) as f64 * 1e-9,
        )
    });
    log.finish()?;
    Ok(BenchReport {
        warmup_ticks: warmup,
        ticks,
        latency_ns: lockstep::bench::percentiles(&latency),
        wall_s,
        cpu_s,
    })
}

/// Runs `f` with this thread bound to `cpu` (if any), restoring the affinity afterwards.
fn with_affinity<T>(cpu: Option<usize>, f: impl FnOnce() -> T) -> T {
    let Some(cpu) = cpu else { return f() };
    // SAFETY: plain affinity calls on the current thread with stack-allocated CPU sets.
    unsafe {
        let size = std::mem::size_of::<libc::cpu_set_t>();
        let mut old: libc::cpu_set_t = std::mem::zeroed();
        let have_old = libc::sched_getaffinity(0, size, &mut old) == 0;
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, size, &set);
        let out = f();
        if have_old {
            libc::sched_setaffinity(0, size, &old);
        }
        out
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn summarize(
    transport: &str,
    wait: &str,
    mode: Option<WaitMode>,
    n: u32,
    scenario: &Scenario,
    reports: &[BenchReport],
) -> BenchResult {
    let pick = |f: &dyn Fn(&BenchReport) -> f64| median(reports.iter().map(f).collect());
    let lat = |i: usize| pick(&|r: &BenchReport| r.latency_ns[i] as f64 / 1000.0);
    let tps = pick(&|r: &BenchReport| r.ticks as f64 / r.wall_s.max(1e-12));
    BenchResult {
        transport: transport.to_string(),
        wait: wait.to_string(),
        mode: mode.map_or("-".to_string(), |m| m.to_string()),
        robots: n,
        ticks: reports[0].ticks,
        warmup_ticks: reports[0].warmup_ticks,
        repeats: reports.len() as u32,
        p50_us: lat(0),
        p90_us: lat(1),
        p99_us: lat(2),
        p999_us: lat(3),
        max_us: lat(4),
        ticks_per_s: tps,
        samples_per_s: tps * (1 + 2 * n) as f64,
        realtime_factor: tps * scenario.step,
        cpu_s_per_tick: pick(&|r: &BenchReport| r.cpu_s / r.ticks.max(1) as f64),
    }
}

/// The results as a Markdown table.
pub fn table(file: &BenchFile) -> String {
    let mut s = String::new();
    let m = &file.machine;
    let _ = writeln!(
        s,
        "machine: {} ({} cores), Linux {}, commit {}\n",
        m.cpu_model,
        m.cores,
        m.kernel,
        &m.git_commit[..m.git_commit.len().min(12)]
    );
    let _ = writeln!(
        s,
        "| transport | wait | N | p50 µs | p90 µs | p99 µs | p99.9 µs | max µs | ticks/s | samples/s | realtime x | CPU µs/tick |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &file.results {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} | {:.0} | {:.0} | {:.1} | {:.1} |",
            r.transport,
            if r.wait == r.mode || r.mode == "-" { r.wait.clone() } else { format!("{} ({})", r.wait, r.mode) },
            r.robots,
            r.p50_us,
            r.p90_us,
            r.p99_us,
            r.p999_us,
            r.max_us,
            r.ticks_per_s,
            r.samples_per_s,
            r.realtime_factor,
            r.cpu_s_per_tick * 1e6
        );
    }
    if let Some(r) = file.results.first() {
        let _ = writeln!(
            s,
            "\n{} timed ticks per run after {} warm-up ticks (excluded); medians of {} run(s). Latency: plant publishes tick k -> it holds every command of tick k.",
            r.ticks, r.warmup_ticks, r.repeats
        );
    }
    let overhead = stack_overhead(file);
    if !overhead.is_empty() {
        let _ = writeln!(
            s,
            "\nStack overhead over the bare transport (iceoryx2 row minus bare row of the same run: our maths, logging and bookkeeping), medians:\n\n| wait | N | p50 µs | p99 µs | CPU µs/tick | ticks/s (iceoryx2 / bare) |\n|---|---|---|---|---|---|"
        );
        for (stack, bare) in overhead {
            let _ = writeln!(
                s,
                "| {} | {} | {:+.1} ({:.1} - {:.1}) | {:+.1} ({:.1} - {:.1}) | {:+.1} ({:.1} - {:.1}) | {:.0} / {:.0} |",
                stack.wait,
                stack.robots,
                stack.p50_us - bare.p50_us,
                stack.p50_us,
                bare.p50_us,
                stack.p99_us - bare.p99_us,
                stack.p99_us,
                bare.p99_us,
                (stack.cpu_s_per_tick - bare.cpu_s_per_tick) * 1e6,
                stack.cpu_s_per_tick * 1e6,
                bare.cpu_s_per_tick * 1e6,
                stack.ticks_per_s,
                bare.ticks_per_s
            );
        }
    }
    s
}

/// The iceoryx2 and bare results of each (wait, N) that has both, in the order of the results.
pub fn stack_overhead(file: &BenchFile) -> Vec<(&BenchResult, &BenchResult)> {
    file.results
        .iter()
        .filter(|r| r.transport == "iceoryx2")
        .filter_map(|stack| {
            file.results
                .iter()
                .find(|b| b.transport == "bare" && b.wait == stack.wait && b.robots == stack.robots)
                .map(|bare| (stack, bare))
        })
        .collect()
}
