//! The runs `bench` times, but the bare and UDS rows ([`super::bare`], [`super::uds`]): the
//! iceoryx2 lockstep through the real `spawn` path (with the live view attached, or robots on a
//! `formation-host` daemon this bench starts), everything in one process, and the CPU
//! placement the baselines share with the iceoryx2 row.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::wait::WaitPolicy;
use bus_types::BenchReport;
use lockstep::bench::cpu_time_ns;
use scenario::Scenario;

use crate::command::spawn;
use crate::reference_run::ReferenceRun;
use crate::run_config::{own_bin_dir, BenchOutput, RunConfig, SpawnConfig};

/// A `formation-host serve` daemon on a free loopback port, paired with this bench through a
/// pairing of its own in `work/pairings` (mutual TLS and access control, as every run), for
/// the zenoh rows; stopped when dropped. Returns it with its endpoint and the pairings.
pub(super) fn bench_daemon(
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

/// [`iceoryx2`] with the live view attached (`spawn --view`) and a client reading its event
/// stream all along, as a browser would.
pub(super) fn iceoryx2_viewed(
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
    let report = iceoryx2_with(
        scenario,
        wait,
        warmup,
        dir,
        Some(addr),
        Default::default(),
        1,
    );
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

/// The iceoryx2 lockstep through the real `spawn` path, timed by the plant, with the robots
/// `robots_per_agent` to an agent process (`spawn --robots-per-agent`).
pub(super) fn iceoryx2(
    scenario: &Scenario,
    wait: WaitPolicy,
    warmup: u64,
    dir: &Path,
    remote: crate::run_config::RemoteSpec,
    robots_per_agent: u32,
) -> anyhow::Result<BenchReport> {
    iceoryx2_with(scenario, wait, warmup, dir, None, remote, robots_per_agent)
}

/// [`iceoryx2`], with the live view on `view` if given.
fn iceoryx2_with(
    scenario: &Scenario,
    wait: WaitPolicy,
    warmup: u64,
    dir: &Path,
    view: Option<std::net::SocketAddr>,
    remote: crate::run_config::RemoteSpec,
    robots_per_agent: u32,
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
        robots_per_agent,
        ..SpawnConfig::new(run, format!("bench-{}", std::process::id()), own_bin_dir()?)
    }
    .with_max_robots(
        crate::run_config::default_capacity(scenario).robots,
        crate::run_config::JOIN_PROCESSES,
    );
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
pub(super) fn in_process(
    scenario: &Scenario,
    warmup: u64,
    dir: &Path,
) -> anyhow::Result<BenchReport> {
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
pub(super) fn with_affinity<T>(cpu: Option<usize>, f: impl FnOnce() -> T) -> T {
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
