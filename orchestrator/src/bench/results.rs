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
    /// The machine's load average just before the first run.
    pub load_before: LoadAverage,
    /// The machine's load average just after the last run.
    pub load_after: LoadAverage,
    /// The short answer printed first: one per robot count ([`short_answer`]).
    pub short_answer: Vec<ShortAnswer>,
    /// One result per configuration.
    pub results: Vec<BenchResult>,
}

/// `/proc/loadavg`'s first three fields: runnable processes averaged over 1, 5 and 15 minutes
/// (all `-1` where it cannot be read).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoadAverage {
    /// Over the last minute.
    pub one_min: f64,
    /// Over the last 5 minutes.
    pub five_min: f64,
    /// Over the last 15 minutes.
    pub fifteen_min: f64,
}

impl LoadAverage {
    /// Reads `/proc/loadavg`.
    pub fn read() -> Self {
        Self::parse(&std::fs::read_to_string("/proc/loadavg").unwrap_or_default())
    }

    /// The first three numbers of a `/proc/loadavg` line.
    pub fn parse(text: &str) -> Self {
        let mut f = text
            .split_whitespace()
            .map(|w| w.parse::<f64>().ok().filter(|v| v.is_finite()));
        let mut next = || f.next().flatten().unwrap_or(-1.0);
        Self {
            one_min: next(),
            five_min: next(),
            fifteen_min: next(),
        }
    }
}

impl std::fmt::Display for LoadAverage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.2} / {:.2} / {:.2}",
            self.one_min, self.five_min, self.fifteen_min
        )
    }
}

/// Simulated seconds the short answer quotes a run of.
pub const SHORT_ANSWER_RUN_S: f64 = 20.0;

/// The short answer for one robot count: how long a 20 s simulated run of the stack takes on
/// this machine, from the iceoryx2 row of `spawn`'s default wait (`auto`; else the first
/// iceoryx2 row, else the first row of that N), and what it costs over the bare transport.
#[derive(Debug, Clone, Serialize)]
pub struct ShortAnswer {
    /// Robots.
    pub robots: u32,
    /// The row quoted: transport and wait.
    pub transport: String,
    /// Its `--wait` policy.
    pub wait: String,
    /// Wall seconds a 20 s simulated run takes at the row's rate (start-up not counted).
    pub wall_s_per_20s_run: f64,
    /// The row's ticks per wall second.
    pub ticks_per_s: f64,
    /// The row's simulated seconds per wall second.
    pub realtime_factor: f64,
    /// The bare row of the same wait and N, if measured: its wall seconds for 20 s.
    pub bare_wall_s_per_20s_run: Option<f64>,
    /// Wall µs per tick of the row minus the bare row's (our maths, logging and bookkeeping).
    pub overhead_us_per_tick: Option<f64>,
    /// The row's p50 latency minus the bare row's, µs.
    pub overhead_p50_us: Option<f64>,
}

/// The short answer for every robot count of `results`, in their order.
pub fn short_answer(results: &[BenchResult]) -> Vec<ShortAnswer> {
    let mut ns: Vec<u32> = Vec::new();
    for r in results {
        if !ns.contains(&r.robots) {
            ns.push(r.robots);
        }
    }
    ns.into_iter()
        .filter_map(|n| {
            let of_n = || results.iter().filter(move |r| r.robots == n);
            let row = of_n()
                .find(|r| r.transport == "iceoryx2" && r.wait == "auto")
                .or_else(|| of_n().find(|r| r.transport == "iceoryx2"))
                .or_else(|| of_n().next())?;
            let bare = of_n().find(|b| b.transport == "bare" && b.wait == row.wait);
            let wall = |r: &BenchResult| SHORT_ANSWER_RUN_S / r.realtime_factor.max(1e-12);
            let per_tick = |r: &BenchResult| 1e6 / r.ticks_per_s.max(1e-12);
            Some(ShortAnswer {
                robots: n,
                transport: row.transport.clone(),
                wait: row.wait.clone(),
                wall_s_per_20s_run: wall(row),
                ticks_per_s: row.ticks_per_s,
                realtime_factor: row.realtime_factor,
                bare_wall_s_per_20s_run: bare.map(wall),
                overhead_us_per_tick: bare.map(|b| per_tick(row) - per_tick(b)),
                overhead_p50_us: bare.map(|b| row.p50_us - b.p50_us),
            })
        })
        .collect()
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

/// The results: the short answer first, the load average, then the Markdown table.
pub fn table(file: &BenchFile) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Short answer: how long a {SHORT_ANSWER_RUN_S:.0} s simulated run takes on this machine (wall time of the lockstep at the measured rate, start-up not counted)\n"
    );
    for a in &file.short_answer {
        let _ = write!(
            s,
            "- N = {}: {:.2} s ({:.0} ticks/s, {:.1}x real time; {} {})",
            a.robots, a.wall_s_per_20s_run, a.ticks_per_s, a.realtime_factor, a.transport, a.wait
        );
        match (
            a.bare_wall_s_per_20s_run,
            a.overhead_us_per_tick,
            a.overhead_p50_us,
        ) {
            (Some(bare), Some(tick), Some(p50)) => {
                let _ = writeln!(
                    s,
                    "; the bare transport alone {bare:.2} s: the stack adds {tick:+.1} µs per tick ({p50:+.1} µs to the p50 latency)"
                );
            }
            _ => {
                let _ = writeln!(s, "; no bare row measured to compare");
            }
        }
    }
    let _ = writeln!(
        s,
        "\nload average (1 / 5 / 15 min): {} before, {} after (on {} cores; a load near or above the cores means other work shared the CPU)\n",
        file.load_before, file.load_after, file.machine.cores
    );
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
