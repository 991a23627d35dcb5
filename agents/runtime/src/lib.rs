//! The agent runtime of the formation co-simulation: one robot's side of the lockstep over
//! iceoryx2 (hello, frames, shares, commands, stop, Ctrl-C, timeouts, wait modes), driving
//! [`lockstep::Agent`] and so any [`agents::Controller`].
//!
//! The `agent` binary of this crate runs the built-in laws of a scenario (see `scenario::laws`).
#![warn(missing_docs)]

mod ports;

pub use ports::{run, Refused};
