//! The one way the tests wait: poll until a condition holds, with a deadline that fails the test
//! (never a bare loop, never a maximum duration asserted of a correct run: iceoryx2's
//! BEST_PRACTICES.md, "Timing tests").

use std::time::{Duration, Instant};

/// The first and the longest pause between two polls: short at first, so that what is awaited
/// is seen within a millisecond or two, then backing off so that polling (say, scanning /proc)
/// does not take a core from the processes awaited.
const FIRST_PAUSE: Duration = Duration::from_millis(1);
const LONGEST_PAUSE: Duration = Duration::from_millis(20);

/// What a loaded two-core machine (a build or another test's runs beside) may add to anything a
/// run promises to do within a time it was configured with: the slack of every timing test.
pub const LOAD_MARGIN: Duration = Duration::from_secs(2);

/// The deadline of something a run promises within `configured` (a timeout it was given, a
/// grace period it has): `configured` plus [`LOAD_MARGIN`].
pub fn deadline_after(configured: Duration) -> Duration {
    configured + LOAD_MARGIN
}

/// `spawn`'s default `--startup-timeout` (`orchestrator spawn --help`): every agent's hello
/// before tick 0 within it, in a run given none.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

/// `spawn`'s default `--tick-timeout` (`orchestrator spawn --help`): every robot's command of a
/// tick within it, in a run given none.
pub const TICK_TIMEOUT: Duration = Duration::from_secs(2);

/// How long a run with `spawn`'s default timeouts may log no new tick before it is stuck (the
/// `stall` of [`Background::wait_for_tick`](crate::Background::wait_for_tick)): its startup,
/// then a tick, each within its timeout, and the margin.
pub const DEFAULT_STALL: Duration =
    Duration::from_secs(STARTUP_TIMEOUT.as_secs() + TICK_TIMEOUT.as_secs() + LOAD_MARGIN.as_secs());

/// Polls `poll` until it returns `Some`, and returns its value; panics when `deadline` has
/// passed first, naming `what` was awaited and the deadline.
///
/// Deadlines are generous (a loaded two-core machine must pass): derive them from the timeouts
/// the run was given, plus a margin.
pub fn wait_until<T>(what: &str, deadline: Duration, poll: impl FnMut() -> Option<T>) -> T {
    poll_until(deadline, poll)
        .unwrap_or_else(|| panic!("timed out after {deadline:?} waiting for {what}"))
}

/// [`wait_until`] that does not panic: `None` when `deadline` has passed first. For a test's
/// clean-up (a `Drop`), which must not panic, and may give up.
pub fn poll_until<T>(deadline: Duration, mut poll: impl FnMut() -> Option<T>) -> Option<T> {
    let start = Instant::now();
    let mut pause = FIRST_PAUSE;
    loop {
        if let Some(value) = poll() {
            return Some(value);
        }
        if start.elapsed() > deadline {
            return None;
        }
        std::thread::sleep(pause);
        pause = (pause * 2).min(LONGEST_PAUSE);
    }
}
