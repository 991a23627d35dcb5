//! Every numeric code of the project, one enum per concept: the kinds, phases and statuses that
//! travel in the bus payloads (as `u32`), and the exit codes of the three
//! processes (as `u8`).
//!
//! The numbers are the wire's and the shell's: they never change without a bump of
//! [`crate::SCHEMA_VERSION`] (bus codes) or a note in docs/cli.md (exit codes). Each enum converts
//! from its raw number with `TryFrom`, which names the concept and the value when it fails:
//!
//! ```
//! use bus_types::codes::Phase;
//! assert_eq!(Phase::try_from(4), Ok(Phase::TimedOut));
//! assert_eq!(Phase::TimedOut.as_u32(), 4);
//! assert_eq!(Phase::try_from(9).unwrap_err().to_string(), "unknown plant phase 9");
//! ```

use std::process::ExitCode;

/// A number that is no variant of the enum it was read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} {value}")]
pub struct UnknownCode {
    /// What the number should have been, e.g. `plant phase`.
    pub what: &'static str,
    /// The number found.
    pub value: u64,
}

/// Implements the conversions of a `#[repr(u32)]` bus code; the variant list must be complete
/// (the `name` match fails to compile otherwise).
macro_rules! bus_code {
    ($ty:ident, $what:literal, [$($v:ident),+ $(,)?]) => {
        impl $ty {
            /// Every variant, in ascending order of value.
            pub const ALL: &'static [$ty] = &[$($ty::$v),+];

            /// What the number means, as error messages name it.
            pub const WHAT: &'static str = $what;

            /// The number on the wire.
            pub const fn as_u32(self) -> u32 {
                self as u32
            }

            /// The variant's Rust name.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$v => stringify!($v)),+
                }
            }
        }

        impl TryFrom<u32> for $ty {
            type Error = UnknownCode;
            fn try_from(value: u32) -> Result<Self, UnknownCode> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|c| c.as_u32() == value)
                    .ok_or(UnknownCode {
                        what: $what,
                        value: value.into(),
                    })
            }
        }

        impl From<$ty> for u32 {
            fn from(c: $ty) -> u32 {
                c.as_u32()
            }
        }
    };
}

/// Implements the conversions of a `#[repr(u8)]` exit code; the variant list must be complete.
macro_rules! exit_code {
    ($ty:ident, $what:literal, [$($v:ident),+ $(,)?]) => {
        impl $ty {
            /// Every variant, in ascending order of value.
            pub const ALL: &'static [$ty] = &[$($ty::$v),+];

            /// What the number means, as error messages name it.
            pub const WHAT: &'static str = $what;

            /// The process's exit status.
            pub const fn code(self) -> u8 {
                self as u8
            }

            /// The variant's Rust name.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$v => stringify!($v)),+
                }
            }
        }

        impl TryFrom<u8> for $ty {
            type Error = UnknownCode;
            fn try_from(value: u8) -> Result<Self, UnknownCode> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|c| c.code() == value)
                    .ok_or(UnknownCode {
                        what: $what,
                        value: value.into(),
                    })
            }
        }

        /// From `std::process::ExitStatus::code`, which is 0 to 255 on Unix; a negative value
        /// is reported as its 32-bit two's complement.
        impl TryFrom<i32> for $ty {
            type Error = UnknownCode;
            fn try_from(value: i32) -> Result<Self, UnknownCode> {
                let unknown = UnknownCode {
                    what: $what,
                    value: u64::from(value as u32),
                };
                u8::try_from(value)
                    .map_err(|_| unknown)
                    .and_then(Self::try_from)
            }
        }

        impl From<$ty> for u8 {
            fn from(c: $ty) -> u8 {
                c.code()
            }
        }

        impl From<$ty> for ExitCode {
            fn from(c: $ty) -> ExitCode {
                ExitCode::from(c.code())
            }
        }
    };
}

/// Kind of a [`Command`](crate::Command) sample (field `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum CommandKind {
    /// The voltages of tick `tick`: the agent's answer to that tick's frame.
    Voltages = 0,
    /// "I am ready": the agent's ports exist. Repeated every 50 ms until the robot is active in
    /// a frame; only `robot`, `pid` and `schema` are read.
    Hello = 1,
}
bus_code!(CommandKind, "command kind", [Voltages, Hello]);

/// Kind of a [`PlantControl`](crate::PlantControl) message (field `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControlKind {
    /// Run every tick up to and including `tick` (`u64::MAX`: no limit); used for pacing.
    RunUntil = 0,
    /// Stop: at the next tick boundary, or at once while the plant waits for commands (the tick
    /// in progress is then not logged); flush the log, tell the agents, exit.
    Stop = 1,
    /// A follower will join: admit `robot` at the first tick boundary after its hello (from
    /// process `pid`, unless 0), with `leader`, `separation_m`, `bearing_rad`, `friction` and, if
    /// `has_pose`, the pose.
    AddRobot = 2,
    /// `robot` leaves (after the current tick, or, while its join is pending, at once); with
    /// `reassign` = 1 its followers then follow its own leader at the same separation and bearing.
    RemoveRobot = 3,
}
bus_code!(
    ControlKind,
    "control kind",
    [RunUntil, Stop, AddRobot, RemoveRobot]
);

/// Kind of a [`PlantEvent`](crate::PlantEvent) (field `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum EventKind {
    /// `robot` is in the simulation from tick `tick` on, following `leader`.
    Joined = 0,
    /// `robot` left; its last logged tick is `tick - 1`.
    Left = 1,
    /// `robot`'s pending join was cancelled before it was admitted.
    JoinDropped = 2,
    /// `robot` now follows `leader` (a reassignment), from tick `tick` on.
    Relinked = 3,
}
bus_code!(
    EventKind,
    "plant event kind",
    [Joined, Left, JoinDropped, Relinked]
);

/// Kind of a [`Request`](crate::Request) (field `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum RequestKind {
    /// Start one more follower (`orchestrator add-follower`).
    AddFollower = 0,
    /// Remove a robot (`orchestrator remove`).
    Remove = 1,
}
bus_code!(RequestKind, "request kind", [AddFollower, Remove]);

/// Phase of a [`PlantStatus`](crate::PlantStatus) (field `phase`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Phase {
    /// Waiting for every agent's hello.
    Starting = 0,
    /// Ticking.
    Running = 1,
    /// Every tick done, log flushed.
    Finished = 2,
    /// Stopped on request before the end, log flushed.
    Stopped = 3,
    /// A robot sent no command within the tick timeout; `robot` names it, log flushed.
    TimedOut = 4,
    /// The plant failed otherwise (see its stderr, and `fault_quantity` for a numerical fault),
    /// log flushed as far as possible.
    Failed = 5,
}
bus_code!(
    Phase,
    "plant phase",
    [Starting, Running, Finished, Stopped, TimedOut, Failed]
);

impl Phase {
    /// Whether the run is over: finished, stopped, timed out or failed.
    pub const fn is_over(self) -> bool {
        matches!(
            self,
            Phase::Finished | Phase::Stopped | Phase::TimedOut | Phase::Failed
        )
    }
}

/// Status of a [`Reply`](crate::Reply) (field `status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ReplyStatus {
    /// Done: the robot joined or left at tick `tick`.
    Done = 0,
    /// Refused: a bad request (unknown leader or robot, bad numbers, no id left); nothing changed.
    Refused = 1,
    /// Tried and failed (the agent did not start or was not admitted, the run ended).
    Failed = 2,
}
bus_code!(ReplyStatus, "reply status", [Done, Refused, Failed]);

/// Exit code of the `plant` process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PlantExit {
    /// Every tick done, log flushed.
    Finished = 0,
    /// A failure (see stderr): a bus or IO error, no hello within the startup timeout.
    Failed = 1,
    /// The command line was refused (clap's usage error); the plant did not start.
    Usage = 2,
    /// Stopped on request (orchestrator, SIGINT or SIGTERM), log flushed.
    Stopped = 3,
    /// A robot sent no command within the tick timeout, log flushed.
    TimedOut = 4,
    /// A robot's state or command went non-finite or out of its sanity bounds, log flushed.
    NumericalFault = 5,
}
exit_code!(
    PlantExit,
    "plant exit code",
    [Finished, Failed, Usage, Stopped, TimedOut, NumericalFault]
);

/// Exit code of an `agent` process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum AgentExit {
    /// The run ended normally: the plant's stop frame, the robot's removal, SIGINT or SIGTERM.
    Ok = 0,
    /// A failure (see stderr): a bus error, the plant gone, a controller error.
    Failed = 1,
    /// Bad input: the scenario cannot be loaded, the robot id is not in it (and no `--leader`),
    /// or the command line was refused.
    BadInput = 2,
    /// Refused: another process answers for this robot in the running simulation (its hello
    /// came first; the frame's `owner_pid` names it), so this one is a stray and sent nothing.
    Refused = 3,
}
exit_code!(
    AgentExit,
    "agent exit code",
    [Ok, Failed, BadInput, Refused]
);

/// Exit code of the `orchestrator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum OrchestratorExit {
    /// The run finished and every output was written.
    Ok = 0,
    /// The run failed: a child process died or stopped answering, or an output could not be
    /// written.
    RunFailed = 1,
    /// Bad input: a malformed or invalid scenario, or bad command-line flags.
    BadInput = 2,
    /// Another orchestrator is already running a simulation of the same `--sim` name.
    SimNameInUse = 3,
    /// Stopped by Ctrl-C (SIGINT) or SIGTERM; the partial log was kept.
    Interrupted = 130,
}
exit_code!(
    OrchestratorExit,
    "orchestrator exit code",
    [Ok, RunFailed, BadInput, SimNameInUse, Interrupted]
);

/// Exit code of a `formation-host bridge` process (crate `formation-hosts`), the orchestrator's
/// link to the robots it runs on another host: the orchestrator turns each into a message naming
/// the host and its robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum BridgeExit {
    /// The run ended (the plant's stop frame relayed, or SIGTERM from the orchestrator) and the
    /// host stopped its agents.
    Ok = 0,
    /// A failure (see stderr): a bus or zenoh error.
    Failed = 1,
    /// Bad input: the command line, the scenario or the zenoh configuration was refused.
    BadInput = 2,
    /// The host's `formation-host serve` daemon went away mid-run (its zenoh liveliness token
    /// was withdrawn: the daemon died, or the connection to it was lost).
    HostLost = 3,
    /// The host refused the simulation: another bus schema or layout, or a simulation of that
    /// name already runs there.
    Refused = 4,
    /// No daemon of that host name answered within the startup timeout.
    HostNotFound = 5,
}
exit_code!(
    BridgeExit,
    "bridge exit code",
    [Ok, Failed, BadInput, HostLost, Refused, HostNotFound]
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variant reads back from its number, and the numbers are the ones on the wire.
    #[test]
    fn bus_codes_round_trip_with_their_wire_values() {
        fn check<T>(
            all: &[T],
            as_u32: fn(T) -> u32,
            want: &[(u32, &str)],
            name: fn(T) -> &'static str,
        ) where
            T: Copy + PartialEq + std::fmt::Debug + TryFrom<u32, Error = UnknownCode>,
        {
            let got: Vec<(u32, &str)> = all.iter().map(|c| (as_u32(*c), name(*c))).collect();
            assert_eq!(got, want);
            for c in all {
                assert_eq!(T::try_from(as_u32(*c)), Ok(*c));
            }
        }
        check(
            CommandKind::ALL,
            CommandKind::as_u32,
            &[(0, "Voltages"), (1, "Hello")],
            CommandKind::name,
        );
        check(
            ControlKind::ALL,
            ControlKind::as_u32,
            &[
                (0, "RunUntil"),
                (1, "Stop"),
                (2, "AddRobot"),
                (3, "RemoveRobot"),
            ],
            ControlKind::name,
        );
        check(
            EventKind::ALL,
            EventKind::as_u32,
            &[
                (0, "Joined"),
                (1, "Left"),
                (2, "JoinDropped"),
                (3, "Relinked"),
            ],
            EventKind::name,
        );
        check(
            RequestKind::ALL,
            RequestKind::as_u32,
            &[(0, "AddFollower"), (1, "Remove")],
            RequestKind::name,
        );
        check(
            Phase::ALL,
            Phase::as_u32,
            &[
                (0, "Starting"),
                (1, "Running"),
                (2, "Finished"),
                (3, "Stopped"),
                (4, "TimedOut"),
                (5, "Failed"),
            ],
            Phase::name,
        );
        check(
            ReplyStatus::ALL,
            ReplyStatus::as_u32,
            &[(0, "Done"), (1, "Refused"), (2, "Failed")],
            ReplyStatus::name,
        );
    }

    #[test]
    fn exit_codes_round_trip_with_their_values() {
        fn check<T>(all: &[T], code: fn(T) -> u8, want: &[u8])
        where
            T: Copy
                + PartialEq
                + std::fmt::Debug
                + TryFrom<u8, Error = UnknownCode>
                + TryFrom<i32, Error = UnknownCode>,
        {
            let got: Vec<u8> = all.iter().map(|c| code(*c)).collect();
            assert_eq!(got, want);
            for c in all {
                assert_eq!(T::try_from(code(*c)), Ok(*c));
                assert_eq!(T::try_from(i32::from(code(*c))), Ok(*c));
            }
        }
        check(PlantExit::ALL, PlantExit::code, &[0, 1, 2, 3, 4, 5]);
        check(AgentExit::ALL, AgentExit::code, &[0, 1, 2, 3]);
        check(BridgeExit::ALL, BridgeExit::code, &[0, 1, 2, 3, 4, 5]);
        check(
            OrchestratorExit::ALL,
            OrchestratorExit::code,
            &[0, 1, 2, 3, 130],
        );
    }

    #[test]
    fn an_unknown_number_is_named_with_its_concept() {
        let cases: [(UnknownCode, &str); 12] = [
            (
                CommandKind::try_from(2).unwrap_err(),
                "unknown command kind 2",
            ),
            (
                ControlKind::try_from(4).unwrap_err(),
                "unknown control kind 4",
            ),
            (
                EventKind::try_from(u32::MAX).unwrap_err(),
                "unknown plant event kind 4294967295",
            ),
            (
                RequestKind::try_from(2).unwrap_err(),
                "unknown request kind 2",
            ),
            (Phase::try_from(9).unwrap_err(), "unknown plant phase 9"),
            (
                ReplyStatus::try_from(3).unwrap_err(),
                "unknown reply status 3",
            ),
            (
                PlantExit::try_from(6u8).unwrap_err(),
                "unknown plant exit code 6",
            ),
            (
                PlantExit::try_from(256i32).unwrap_err(),
                "unknown plant exit code 256",
            ),
            (
                PlantExit::try_from(-1i32).unwrap_err(),
                "unknown plant exit code 4294967295",
            ),
            (
                AgentExit::try_from(4u8).unwrap_err(),
                "unknown agent exit code 4",
            ),
            (
                OrchestratorExit::try_from(4u8).unwrap_err(),
                "unknown orchestrator exit code 4",
            ),
            (
                OrchestratorExit::try_from(129i32).unwrap_err(),
                "unknown orchestrator exit code 129",
            ),
        ];
        for (err, text) in cases {
            assert_eq!(err.to_string(), text);
        }
        assert_eq!(
            Phase::try_from(9),
            Err(UnknownCode {
                what: "plant phase",
                value: 9
            })
        );
    }

    #[test]
    fn a_run_is_over_in_exactly_the_final_phases() {
        let over: Vec<Phase> = Phase::ALL.iter().copied().filter(|p| p.is_over()).collect();
        assert_eq!(
            over,
            [
                Phase::Finished,
                Phase::Stopped,
                Phase::TimedOut,
                Phase::Failed
            ]
        );
    }
}
