//! Every exit code of `orchestrator`, in one place.

/// The run finished and every output was written.
pub const OK: u8 = 0;
/// The run failed: a child process died or stopped answering, or an output could not be written.
pub const RUN_FAILED: u8 = 1;
/// Bad input: a malformed or invalid scenario, or bad command-line flags.
pub const BAD_INPUT: u8 = 2;
/// Another orchestrator is already running a simulation of the same `--sim` name.
pub const SIM_NAME_IN_USE: u8 = 3;
/// Stopped by Ctrl-C (SIGINT) or SIGTERM; the partial log was kept.
pub const INTERRUPTED: u8 = 130;
