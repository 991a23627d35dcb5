//! The physical side of the formation co-simulation, as plain functions and structs.
//!
//! Nothing in this library does IO on its own (the CSV writer takes any `Write`), reads a clock or
//! touches the bus (`wire` only converts to and from the bus's message layout): the `plant` binary and the single-process reference run call the same code, so
//! the two agree bit for bit. Equation numbers are those of the paper; section numbers refer to
//! `SPEC.md`.
#![warn(missing_docs)]

pub mod angle;
pub mod body;
pub mod config;
pub mod dynamics;
pub mod log;
pub mod params;
pub mod rk4;
pub mod sanity;
pub mod sensors;
pub mod wire;
pub mod world;

pub use angle::{sgn, wrap};
pub use body::{Body, Pose};
pub use config::{PlantConfig, PlantRobotConfig};
pub use dynamics::{BodyState, StepInput};
pub use params::{ActuatorModel, BodyParams, Disturbance, Friction, LoadChange, PlantParams};
pub use sanity::{NumericalFault, Quantity, SanityLimits};
pub use sensors::{slot_pose, FormationError, OwnMeasurement, Sensed};
pub use world::{LeaderLink, Measurement, Plant, PlantRobot};
