//! The physical side of the formation co-simulation, as plain functions and structs.
//!
//! Nothing in this crate does IO, reads a clock or touches a bus: it depends on maths, serde and
//! rayon only (a large run spreads its robots over threads, with the same results:
//! [`parallel`]), so that a robot model can be embedded anywhere. The tick core (crate `lockstep`) drives
//! it identically in every runner, so they agree bit for bit. Equation numbers are those of the
//! paper; section numbers refer to docs/model.md.
#![warn(missing_docs)]

pub mod angle;
pub mod body;
pub mod config;
pub mod dynamics;
pub mod parallel;
pub mod params;
pub mod plant;
pub mod rk4;
pub mod sanity;
pub mod sensors;
pub mod state;

pub use angle::{sgn, wrap};
pub use body::{Body, Pose};
pub use config::{PlantConfig, PlantRobotConfig};
pub use dynamics::StepInput;
pub use params::{ActuatorModel, BodyParams, Disturbance, Friction, LoadChange, PlantParams};
pub use plant::{Measurement, Plant, PlantRobot, Slot};
pub use sanity::{BadStart, NumericalFault, Quantity, SanityLimits, StartField};
pub use sensors::{slot_pose, FormationError, LeaderSensing, OwnMeasurement};
pub use state::BodyState;
