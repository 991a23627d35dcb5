//! Scenarios of the formation co-simulation: every number of a run, read from TOML, validated
//! and resolved; the generated formations (`wedge`, `column`, `tree`); and the registry of the
//! control laws a scenario robot can pick.
//!
//! This is the one home of a run's description: the orchestrator resolves it, the agent runtime
//! builds a robot's controller from it, and the plant's configuration is derived from it.
#![warn(missing_docs)]

pub mod control;
pub mod formation;
pub mod laws;
pub mod limits;
pub mod scenario;

pub use control::{AgentCommand, ControllerSpec};
pub use laws::{build_controller, try_build_controller, LAWS};
pub use scenario::{
    check_start, generated_friction, ControlSettings, PoseSpec, RobotSpec, Scenario, ScenarioError,
    ScenarioFileError, StartError,
};
