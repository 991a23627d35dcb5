//! What crosses between the plant's side and a robot's side within one tick, in the domain's
//! types (their wire forms are `bus_types::RobotMeasurement` and `bus_types::Command`).

use agents::ControlOutput;
use plant::Measurement;

/// What the plant tells robot `robot` at tick `k` (step 1): its measurement, the leader it
/// senses, and the leader it will sense from tick `k + 1` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotMeasurement {
    /// The robot's id.
    pub robot: u32,
    /// Own pose and velocities, and for a follower the sensed separation and bearing.
    pub measurement: Measurement,
    /// The leader whose share the robot reads at this tick (`None`: no leader sensed).
    pub leader: Option<u32>,
    /// The leader from the next tick on: differs from `leader` one tick before a reassignment,
    /// so that a follower over a bus can subscribe to its new leader's share in time.
    pub next_leader: Option<u32>,
    /// The process (pid) whose commands count for the robot: the one whose hello the plant
    /// heard first (see [`crate::membership`]); `None` in a run without hellos (in-process).
    pub owner: Option<u32>,
}

/// A robot's answer to tick `k` (steps 2 and 3): its voltages `u_k`, its controller's
/// diagnostics, and for a follower the tick its leader sent the share it used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The tick it answers.
    pub tick: u64,
    /// The robot's id.
    pub robot: u32,
    /// `u_k` and the diagnostics for the logs.
    pub output: ControlOutput,
    /// The tick of the leader's share it acted on; `None` when it has heard none yet, or for a
    /// robot without a leader.
    pub heard: Option<u64>,
}
