//! The orchestrator of the formation co-simulation: the single-process reference run, the
//! multi-process lockstep over iceoryx2, and their outputs.
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod command;
pub mod cosim;
pub mod interrupt;
pub mod palette;
pub mod plot;
pub mod progress;
pub mod reference_run;
pub mod repair;
pub mod run_config;
pub mod setup;
pub mod sweep;
/// `summary.json` (in `lockstep`: the plant process computes it too).
pub use lockstep::summary;
pub mod view;
