//! What a person watching a run sees: a progress bar (finite runs) or a one-line status
//! (unbounded runs) on stderr with tick, simulated time, robots and ticks per second, shown once
//! a run has lasted a second and only when stdout is a terminal (no bar when output is piped);
//! and the wall-clock pacing of `--realtime`.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The status display of one run.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    h: f64,
    shown: std::cell::Cell<bool>,
    wanted: bool,
}

/// Runs shorter than this show no progress.
const SHOW_AFTER: Duration = Duration::from_secs(1);

impl Progress {
    /// A display for a run of `last_tick + 1` ticks (unbounded: `None`) of step `h` s.
    pub fn new(last_tick: Option<u64>, h: f64) -> Self {
        let bar = match last_tick {
            Some(k) => ProgressBar::new(k + 1).with_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} ticks  {msg}")
                    .expect("valid template"),
            ),
            None => ProgressBar::new_spinner().with_style(
                ProgressStyle::with_template("{spinner} tick {pos}  {msg}")
                    .expect("valid template"),
            ),
        };
        bar.set_draw_target(ProgressDrawTarget::hidden());
        Self {
            bar,
            start: Instant::now(),
            h,
            shown: std::cell::Cell::new(false),
            wanted: std::io::IsTerminal::is_terminal(&std::io::stdout()),
        }
    }

    /// Shows that tick `tick` is done with `robots` robots.
    pub fn update(&self, tick: u64, robots: usize) {
        if !self.shown.get() {
            if !self.wanted || self.start.elapsed() < SHOW_AFTER {
                return;
            }
            self.bar
                .set_draw_target(ProgressDrawTarget::stderr_with_hz(4));
            self.shown.set(true);
        }
        let rate = tick as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_position(tick);
        self.bar.set_message(format!(
            "t = {:.3} s  robots {robots}  {rate:.0} ticks/s",
            tick as f64 * self.h
        ));
    }

    /// Removes the display.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Wall-clock pacing of `--realtime FACTOR`: simulated time runs `factor` times as fast as wall
/// time (1.0 = real time).
#[derive(Debug, Clone, Copy)]
pub struct Pacing {
    start: Instant,
    factor: f64,
    h: f64,
}

impl Pacing {
    /// Starts the clock now.
    pub fn new(factor: f64, h: f64) -> Self {
        Self {
            start: Instant::now(),
            factor,
            h,
        }
    }

    /// The last tick whose simulated time has come.
    pub fn permitted_tick(&self) -> u64 {
        (self.start.elapsed().as_secs_f64() * self.factor / self.h).floor() as u64
    }

    /// How long until tick `k` may run (zero if it may now). Saturates: a huge step paced
    /// slowly gives a wait that only a stop request ends.
    pub fn until(&self, k: u64) -> Duration {
        let at = bus_types::time::saturating_seconds(k as f64 * self.h / self.factor);
        at.saturating_sub(self.start.elapsed())
    }
}

/// The slowest `--realtime` pace: a thousandth of real time (a 1 ms tick a second).
pub const MIN_REALTIME: f64 = 1e-3;

/// The fastest `--realtime` pace: a thousand times real time (beyond it no run is paced: a
/// tick of the paper's 1 ms step would be due every microsecond).
pub const MAX_REALTIME: f64 = 1e3;

/// Parses `--realtime FACTOR`: simulated seconds per wall second, in
/// `[MIN_REALTIME, MAX_REALTIME]`.
pub fn parse_factor(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if (MIN_REALTIME..=MAX_REALTIME).contains(&f) => Ok(f),
        _ => Err(format!(
            "`{s}` is not a pace in [{MIN_REALTIME}, {MAX_REALTIME}] (simulated seconds per wall second; 1.0 = real time)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pace_is_bounded_and_its_waits_never_overflow() {
        for good in ["0.001", "1", "2.5", "1000"] {
            assert!(parse_factor(good).is_ok(), "{good}");
        }
        for bad in ["0", "-1", "1e-10", "1e-300", "1000.5", "inf", "nan", "x"] {
            assert!(parse_factor(bad).is_err(), "{bad}");
        }
        // The slowest pace of the largest step: a wait without end, not a panic.
        let p = Pacing::new(MIN_REALTIME, 1e300);
        assert!(p.until(u64::MAX) > Duration::from_secs(u64::MAX / 2));
        assert_eq!(p.permitted_tick(), 0);
    }
}
