//! The orchestrator of the formation co-simulation: the single-process reference run, the
//! multi-process lockstep over iceoryx2, and their outputs.
#![warn(missing_docs)]

pub mod bench;
pub mod children;
pub mod cli;
pub mod command;
pub mod interrupt;
pub mod launcher;
pub mod membership;
pub mod plot;
pub mod progress;
pub mod reference_run;
pub mod remote;
pub mod repair;
pub mod run_config;
pub mod setup;
pub mod simbus;
pub mod summary;
pub mod view;
pub mod watch;
