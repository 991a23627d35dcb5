//! A scenario's items under one path, `scenario::scenario::NAME`: the model ([`Scenario`], its
//! robots and poses), its errors, the built-in scenarios, the bounds of validation, the start
//! check and the friction generator.

pub use crate::error::{shown, Cycle, IdList, ScenarioError, ScenarioFileError, StartError};
pub use crate::load::BUILTIN;
pub use crate::model::{ControlSettings, PoseSpec, RobotSpec, Scenario, MAX_ROBOT_ID};
pub use crate::resolve::generated_friction;
pub use crate::start::check_start;
pub use crate::validate::{MAX_RBF_UNITS, MAX_TICKS};
