//! What the plant process is told about a run: the physics only (no gains, no reference).
//!
//! The orchestrator derives it from the scenario (`agents::Scenario::plant_config`) and writes it
//! to `OUT/plant.toml`; the single-process reference run builds its plant from the same value.

use serde::{Deserialize, Serialize};

use crate::body::Pose;
use crate::params::{Friction, PlantParams};
use crate::plant::{Plant, Slot};

/// One robot body and, for a follower, its desired place (for the logged formation error).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantRobotConfig {
    /// Robot id.
    pub id: u32,
    /// Initial axle-midpoint pose (heading in rad); the robot starts at rest.
    pub pose: Pose,
    /// Friction coefficients.
    pub friction: Friction,
    /// Leader and desired separation (m) and bearing (rad), for a follower.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot: Option<Slot>,
}

/// Everything the plant process needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Step `h`, in s.
    pub step: f64,
    /// Last tick `K`; none for a run until stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_tick: Option<u64>,
    /// Body, load change, disturbance.
    pub params: PlantParams,
    /// The robots at tick 0.
    pub robots: Vec<PlantRobotConfig>,
}

impl PlantConfig {
    /// The plant at tick 0.
    pub fn plant(&self) -> Plant {
        let mut plant = Plant::new(self.params);
        for r in &self.robots {
            plant.add_robot(r.id, r.pose, r.friction, r.slot);
        }
        plant
    }
}
