//! The agent runtime of the formation co-simulation: one robot's side of the lockstep over
//! iceoryx2 (hello, frames, shares, commands, stop, Ctrl-C, timeouts, wait modes), driving
//! [`lockstep::Agent`] and so any [`agents::Controller`].
//!
//! It is also the SDK for a law written outside this workspace: `fn main() -> ExitCode {
//! agent_runtime::run(|robot| MyLaw::new(robot)) }` is a complete agent (see [`sdk`]), and a
//! crate that depends on this one alone has every type a controller needs (re-exported below:
//! [`agents`], [`plant`], [`scenario`], [`bus_types`], [`lockstep`], [`nalgebra`], [`toml`]). The
//! `agent` binary of this crate runs the built-in laws of a scenario (see `scenario::laws`).
#![warn(missing_docs)]

pub mod ports;
pub mod sdk;

pub use ports::{run_on_bus, Refused};
pub use sdk::{run, try_run, Robot};

// Everything a controller needs, so that a law of one's own depends on this crate alone (by git
// or by path): the controller trait and its types, the robot model, the scenario, the protocol,
// and the crates of the types they use.
pub use agents;
pub use bus_types;
pub use lockstep;
pub use nalgebra;
pub use plant;
pub use scenario;
pub use toml;
