//! What a benchmarked lockstep reports: the plant's per-tick latency and the CPU time of every
//! process, for `orchestrator bench`. Crosses a process boundary as a small JSON file.

use serde::{Deserialize, Serialize};

/// Figures of one benchmarked run, over its timed ticks (warm-up excluded).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Warm-up ticks run before timing started.
    pub warmup_ticks: u64,
    /// Ticks timed.
    pub ticks: u64,
    /// Per-tick latency from publishing tick k's measurements to holding every command of
    /// tick k, in ns: 50th, 90th, 99th, 99.9th percentile and maximum. No outlier is dropped.
    pub latency_ns: [u64; 5],
    /// Wall time of the timed ticks, in s.
    pub wall_s: f64,
    /// CPU time of every process of the run (the plant and all agents) over the timed ticks,
    /// in s.
    pub cpu_s: f64,
}

/// CPU time a process has used so far, in ns: the sum over its threads of
/// `/proc/PID/task/TID/schedstat` (time on CPU, ns). `None` if the process is gone.
pub fn cpu_time_ns(pid: u32) -> Option<u64> {
    let dir = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let mut total = 0u64;
    for task in dir.flatten() {
        let Ok(s) = std::fs::read_to_string(task.path().join("schedstat")) else {
            continue;
        };
        total += s
            .split_whitespace()
            .next()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0);
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_cpu_time_grows() {
        let me = std::process::id();
        let a = cpu_time_ns(me).unwrap();
        let mut x = 0u64;
        for i in 0..5_000_000u64 {
            x = x.wrapping_add(i * i);
        }
        std::hint::black_box(x);
        assert!(cpu_time_ns(me).unwrap() > a);
        assert_eq!(cpu_time_ns(u32::MAX), None);
    }
}
