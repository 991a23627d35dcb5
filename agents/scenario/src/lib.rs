//! Scenarios of the formation co-simulation: every number of a run, read from TOML, validated
//! and resolved; the generated formations (`wedge`, `column`, `tree`); and the registry of the
//! control laws a scenario robot can pick.
//!
//! This is the one home of a run's description: the orchestrator resolves it, the agent runtime
//! builds a robot's controller from it, and the plant's configuration is derived from it.
#![warn(missing_docs)]

pub mod control;
mod error;
pub mod formation;
pub mod laws;
pub mod limits;
mod load;
mod model;
mod resolve;
mod start;
mod validate;

pub use control::{AgentCommand, ControllerSpec};
pub use error::{shown, Cycle, IdList, ScenarioError, ScenarioFileError, StartError};
pub use laws::{build_controller, try_build_controller, LAWS};
pub use load::BUILTIN;
pub use model::{ControlSettings, GroupSpec, PoseSpec, RobotSpec, Scenario, MAX_ROBOT_ID};
pub use resolve::generated_friction;
pub use start::check_start;
pub use validate::{MAX_RBF_UNITS, MAX_TICKS};
