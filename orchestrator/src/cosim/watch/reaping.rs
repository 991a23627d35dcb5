//! What the run loop does about one robot's agent, from the robot's membership state: the
//! decisions of [`Watch::reap`](super::Watch), written as plain functions so that they are
//! tested here.

use std::time::Instant;

use super::{GRACE, JOIN_LIMIT};
use crate::cosim::roster::State;

/// An agent still running.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Running {
    /// Nothing to do.
    Keep,
    /// A joiner the plant has not admitted within [`JOIN_LIMIT`]: kill it, cancel its join.
    KillJoiner {
        /// Its tool's request.
        nonce: u64,
    },
    /// An agent out of the simulation that has not exited within [`GRACE`]: kill it, free its
    /// id.
    KillLeaver {
        /// Whether the log has its rows.
        logged: bool,
    },
}

/// An agent that exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Exited {
    /// A joiner that died in its handshake: drop it, cancel its join; the run goes on.
    DropJoiner {
        /// Its tool's request.
        nonce: u64,
    },
    /// Out of the simulation: its exit is expected, and its id is free now.
    Release {
        /// Whether the log has its rows.
        logged: bool,
    },
    /// A robot the membership does not hold (already released): forget the handle.
    Forget,
    /// A robot of the lockstep died (any exit but 0): the run ends.
    EndRun,
    /// A robot of the lockstep exited 0: the plant ended the run, and it leaves as told.
    Expected,
}

/// What to do about a running agent whose robot is in `state`, at `now`.
pub(super) fn running(state: Option<State>, now: Instant) -> Running {
    match state {
        Some(State::Joining { nonce, since }) if now.duration_since(since) > JOIN_LIMIT => {
            Running::KillJoiner { nonce }
        }
        Some(State::Gone { logged, since }) if now.duration_since(since) > GRACE => {
            Running::KillLeaver { logged }
        }
        _ => Running::Keep,
    }
}

/// What to do about an agent that exited (`success`: with code 0) whose robot is in `state`.
pub(super) fn exited(state: Option<State>, success: bool) -> Exited {
    match state {
        Some(State::Joining { nonce, .. }) => Exited::DropJoiner { nonce },
        Some(State::Gone { logged, .. }) => Exited::Release { logged },
        None => Exited::Forget,
        Some(State::Active | State::Leaving { .. }) if !success => Exited::EndRun,
        Some(State::Active | State::Leaving { .. }) => Exited::Expected,
    }
}

/// What to do with a running agent process, from the verdicts of [`running`] for each robot
/// it runs: a joiner overdue is dropped; a process is killed only once every one of its robots
/// is out of the simulation and overdue (a group's process runs on for its other robots).
pub(super) fn running_process(verdicts: &[Running]) -> Running {
    if let Some(joiner) = verdicts
        .iter()
        .find(|v| matches!(v, Running::KillJoiner { .. }))
    {
        return *joiner;
    }
    match verdicts.first() {
        Some(first @ Running::KillLeaver { .. })
            if verdicts
                .iter()
                .all(|v| matches!(v, Running::KillLeaver { .. })) =>
        {
            *first
        }
        _ => Running::Keep,
    }
}

/// A joiner overdue in the process of a group (`add-follower --into-group`), from the verdicts
/// of [`running`] for each robot the process runs: its index among them and its tool's request.
/// Only its join is dropped; the process runs on for the others.
pub(super) fn overdue_joiner_of_group(verdicts: &[Running]) -> Option<(usize, u64)> {
    if verdicts.len() < 2 {
        return None;
    }
    verdicts.iter().enumerate().find_map(|(i, v)| match v {
        Running::KillJoiner { nonce } => Some((i, *nonce)),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn a_groups_process_is_killed_only_once_each_of_its_robots_is_out_and_overdue() {
        let leaver = Running::KillLeaver { logged: true };
        assert_eq!(running_process(&[leaver]), leaver);
        assert_eq!(running_process(&[leaver, leaver]), leaver);
        assert_eq!(running_process(&[leaver, Running::Keep]), Running::Keep);
        assert_eq!(running_process(&[Running::Keep, leaver]), Running::Keep);
        assert_eq!(running_process(&[Running::Keep]), Running::Keep);
        assert_eq!(running_process(&[]), Running::Keep);
        let joiner = Running::KillJoiner { nonce: 3 };
        assert_eq!(running_process(&[joiner]), joiner);
    }

    #[test]
    fn a_joiner_overdue_in_a_group_is_dropped_alone() {
        let joiner = Running::KillJoiner { nonce: 5 };
        assert_eq!(
            overdue_joiner_of_group(&[Running::Keep, Running::Keep, joiner]),
            Some((2, 5))
        );
        assert_eq!(
            overdue_joiner_of_group(&[joiner]),
            None,
            "a process of its own"
        );
        assert_eq!(
            overdue_joiner_of_group(&[Running::Keep, Running::KillLeaver { logged: true }]),
            None
        );
    }

    #[test]
    fn a_joiner_is_given_the_join_limit_and_then_dropped() {
        let since = Instant::now();
        let joining = Some(State::Joining { nonce: 7, since });
        assert_eq!(running(joining, since + JOIN_LIMIT), Running::Keep);
        assert_eq!(
            running(joining, since + JOIN_LIMIT + Duration::from_millis(1)),
            Running::KillJoiner { nonce: 7 }
        );
    }

    #[test]
    fn a_robot_out_of_the_run_is_given_the_grace_and_then_killed() {
        let since = Instant::now();
        let gone = Some(State::Gone {
            logged: true,
            since,
        });
        assert_eq!(running(gone, since + GRACE), Running::Keep);
        assert_eq!(
            running(gone, since + GRACE + Duration::from_millis(1)),
            Running::KillLeaver { logged: true }
        );
        // Robots in the lockstep are never killed for their age.
        let long_after = since + JOIN_LIMIT + GRACE + Duration::from_secs(3600);
        assert_eq!(running(Some(State::Active), long_after), Running::Keep);
        assert_eq!(
            running(Some(State::Leaving { nonce: 1 }), long_after),
            Running::Keep
        );
        assert_eq!(running(None, long_after), Running::Keep);
    }

    #[test]
    fn only_a_robot_of_the_lockstep_that_dies_ends_the_run() {
        let since = Instant::now();
        for success in [true, false] {
            assert_eq!(
                exited(Some(State::Joining { nonce: 3, since }), success),
                Exited::DropJoiner { nonce: 3 }
            );
            assert_eq!(
                exited(
                    Some(State::Gone {
                        logged: false,
                        since
                    }),
                    success
                ),
                Exited::Release { logged: false }
            );
            assert_eq!(exited(None, success), Exited::Forget);
        }
        assert_eq!(exited(Some(State::Active), false), Exited::EndRun);
        assert_eq!(
            exited(Some(State::Leaving { nonce: 2 }), false),
            Exited::EndRun
        );
        assert_eq!(exited(Some(State::Active), true), Exited::Expected);
        assert_eq!(
            exited(Some(State::Leaving { nonce: 2 }), true),
            Exited::Expected
        );
    }
}
