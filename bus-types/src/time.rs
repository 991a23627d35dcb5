//! Seconds as [`Duration`]s, and sleeps that a stop request cuts short: the one conversion of a
//! number of seconds from a flag, a file or the bus into a `Duration` ([`seconds`],
//! [`parse_seconds`]), for the orchestrator, the plant, the agents and the tools alike, so that
//! no NaN, negative, zero or huge value reaches a sleep or a deadline (`Duration::from_secs_f64`
//! panics on them); and the sliced sleep every process uses, so that Ctrl-C and SIGTERM are
//! acted on within [`SLICE`] whatever the sleep's length.

use std::time::{Duration, Instant};

/// The shortest timeout or wait a flag may ask for: a millisecond (a shorter one would round
/// to a `Duration` the processes cannot tell from none).
pub const MIN_SECONDS: f64 = 1e-3;

/// The longest timeout or wait a flag may ask for: a day.
pub const MAX_SECONDS: f64 = 86_400.0;

/// The longest any sleep lasts before it looks at its stop flag again: a signal is acted on
/// within this (and docs/cli.md promises 100 ms).
pub const SLICE: Duration = Duration::from_millis(20);

/// Seconds, from a flag or a file, as a [`Duration`]: a number in
/// `[MIN_SECONDS, MAX_SECONDS]` (NaN, infinities, zero and negatives are refused).
pub fn seconds(value: f64) -> Result<Duration, String> {
    if (MIN_SECONDS..=MAX_SECONDS).contains(&value) {
        Ok(Duration::from_secs_f64(value))
    } else {
        Err(format!(
            "{value} is not a number of seconds in [{MIN_SECONDS}, {MAX_SECONDS}]"
        ))
    }
}

/// A clap parser of [`seconds`].
pub fn parse_seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    seconds(v)
        .map_err(|_| format!("`{s}` is not a number of seconds in [{MIN_SECONDS}, {MAX_SECONDS}]"))
}

/// A computed span of seconds (a pacing target, say) as a [`Duration`], saturating: NaN and
/// negatives are zero, anything beyond `Duration::MAX` is `Duration::MAX`. For spans the
/// program computes, never for numbers read from outside (those go through [`seconds`]).
pub fn saturating_seconds(value: f64) -> Duration {
    if value.is_nan() || value <= 0.0 {
        Duration::ZERO
    } else {
        Duration::try_from_secs_f64(value).unwrap_or(Duration::MAX)
    }
}

/// Sleeps for `d` in slices of at most [`SLICE`], and returns early once `stop()` holds;
/// returns whether the whole of `d` was slept.
pub fn sleep_unless(d: Duration, mut stop: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    loop {
        if stop() {
            return false;
        }
        let left = d.saturating_sub(start.elapsed());
        if left.is_zero() {
            return true;
        }
        std::thread::sleep(left.min(SLICE));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_are_a_millisecond_to_a_day() {
        assert_eq!(seconds(0.5), Ok(Duration::from_millis(500)));
        assert_eq!(seconds(MIN_SECONDS), Ok(Duration::from_millis(1)));
        assert_eq!(seconds(MAX_SECONDS), Ok(Duration::from_secs(86_400)));
        for bad in [
            0.0,
            -0.0,
            -1.0,
            1e-4,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e30,
            MAX_SECONDS + 1.0,
        ] {
            assert!(seconds(bad).is_err(), "{bad}");
        }
        for bad in ["inf", "nan", "-1", "0", "x", "", "1e300"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_seconds("2"), Ok(Duration::from_secs(2)));
        assert_eq!(
            parse_seconds("-1").unwrap_err(),
            "`-1` is not a number of seconds in [0.001, 86400]"
        );
    }

    #[test]
    fn computed_spans_saturate() {
        assert_eq!(saturating_seconds(f64::NAN), Duration::ZERO);
        assert_eq!(saturating_seconds(-3.0), Duration::ZERO);
        assert_eq!(saturating_seconds(1e300), Duration::MAX);
        assert_eq!(saturating_seconds(f64::INFINITY), Duration::MAX);
        assert_eq!(saturating_seconds(0.25), Duration::from_millis(250));
    }

    #[test]
    fn a_sleep_ends_within_a_slice_of_its_stop() {
        let start = Instant::now();
        let mut polls = 0;
        let slept = sleep_unless(Duration::MAX, || {
            polls += 1;
            polls > 3
        });
        assert!(!slept);
        // Three slices slept, then the stop was seen; never the whole (endless) sleep.
        assert!(start.elapsed() >= 3 * SLICE);
        assert!(sleep_unless(Duration::from_millis(1), || false));
    }
}
