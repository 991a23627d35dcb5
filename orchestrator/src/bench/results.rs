//! What `bench` reports: the figures of one configuration ([`BenchResult`], medians over its
//! runs), the machine they were measured on, the JSON of `--json` ([`BenchFile`]) and the
//! Markdown table printed, with the stack's overhead over the bare transport.

use std::fmt::Write as _;

use bus_types::wait::WaitMode;
use bus_types::BenchReport;
use scenario::Scenario;
use serde::Serialize;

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

/// The median of `v` (the mean of the middle two for an even count).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The figures of `reports`, the runs of one configuration: the median of each.
pub(super) fn summarize(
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
