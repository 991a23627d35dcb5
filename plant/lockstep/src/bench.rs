//! The bench's clocks, shared by the plant process and the bench's baselines (the bare iceoryx2
//! lockstep and the Unix-socket one): a latency histogram, its percentiles, and the CPU time of
//! a process. The one module of this crate that reads clocks; nothing of the tick core uses it.

/// A latency histogram in ns, 1 ns to 100 s at 3 significant digits.
pub fn latency_histogram() -> hdrhistogram::Histogram<u64> {
    hdrhistogram::Histogram::new_with_bounds(1, 100_000_000_000, 3).expect("valid bounds")
}

/// p50, p90, p99, p99.9 and the maximum of `h`, as [`BenchReport::latency_ns`] holds them.
pub fn percentiles(h: &hdrhistogram::Histogram<u64>) -> [u64; 5] {
    [
        h.value_at_quantile(0.5),
        h.value_at_quantile(0.9),
        h.value_at_quantile(0.99),
        h.value_at_quantile(0.999),
        h.max(),
    ]
}

/// CPU time a process has used so far (all its threads), in ns; `None` if it is gone.
///
/// Reads the process's CPU-time clock (`clock_getcpuclockid`), which counts the running slice
/// too; falls back to the sum of `/proc/PID/task/TID/schedstat`, which lags by up to a
/// scheduler tick.
pub fn cpu_time_ns(pid: u32) -> Option<u64> {
    let mut clock: libc::clockid_t = 0;
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: both calls only write to the locals passed.
    let ok = unsafe {
        libc::clock_getcpuclockid(pid as libc::pid_t, &mut clock) == 0
            && libc::clock_gettime(clock, &mut ts) == 0
    };
    if ok {
        return Some(ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64);
    }
    schedstat_ns(pid)
}

fn schedstat_ns(pid: u32) -> Option<u64> {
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
        // Above any pid_max (at most 2^22).
        assert_eq!(cpu_time_ns(0x3fff_fff0), None);
    }
}
