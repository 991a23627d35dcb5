//! The controllers of the formation co-simulation, as plain code: the paper's leader and follower
//! laws, the RBF network and its adaptation, the virtual reference robot, and scenarios.
//!
//! No IO beyond reading a scenario file, no clock, no globals: the `agent` binary and the
//! single-process reference run call the same code, so the two agree bit for bit.
#![warn(missing_docs)]

pub mod adaptation;
pub mod controller;
pub mod follower;
pub mod formation;
pub mod laws;
pub mod leader;
pub mod link;
pub mod rbf;
pub mod reference;
pub mod scenario;
pub mod wire;

pub use controller::{
    ControlError, ControlOutput, Controller, Diagnostics, LeaderObservation, LeaderShare,
    Observation,
};
pub use laws::build_controller;
pub use link::{LinkReceiver, LinkSettings};
pub use scenario::{RobotSpec, Scenario, ScenarioError, ScenarioFileError};
