//! The agent runtime of the formation co-simulation: one robot's side of the lockstep over
//! iceoryx2 (hello, frames, shares, commands, stop, Ctrl-C, timeouts, wait modes), driving
//! [`lockstep::Agent`] and so any [`agents::Controller`].
//!
//! It is also the SDK for a law written outside this workspace: `fn main() -> ExitCode {
//! agent_runtime::run(|robot| MyLaw::new(robot)) }` is a complete agent (see [`sdk`]). The
//! `agent` binary of this crate runs the built-in laws of a scenario (see `scenario::laws`).
#![warn(missing_docs)]

pub mod ports;
pub mod sdk;

pub use ports::{run_on_bus, Refused};
pub use sdk::{run, try_run, Robot};
