//! Plant to agents: the measurement frame of every tick. Units are in the field docs; angles in
//! rad.

use iceoryx2::prelude::ZeroCopySend;

/// What the plant measures of one robot at tick `k` (docs/model.md §1, Sensors).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::RobotMeasurement")]
pub struct RobotMeasurement {
    /// 1 if the robot is in the simulation at this tick, 0 for an empty entry (all of whose
    /// fields are 0).
    pub active: u32,
    /// 1 if `separation_m` and `bearing_rad` hold the sensing of a leader, else 0.
    pub has_leader: u32,
    /// The leader sensed at this tick ([`NO_ROBOT`] for none).
    pub leader: u32,
    /// The leader from the next tick on: differs from `leader` one tick before a reassignment,
    /// so that the follower can subscribe to its new leader's share in time.
    pub next_leader: u32,
    /// Process id of the agent whose commands count for this robot: the one whose hello the
    /// plant heard first. An agent of another pid that finds its robot's entry active with this
    /// pid is a stray and exits ([`AgentExit::Refused`](crate::codes::AgentExit::Refused)).
    pub owner_pid: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// Axle midpoint `x`, in m.
    pub x_m: f64,
    /// Axle midpoint `y`, in m.
    pub y_m: f64,
    /// Heading `theta` (unwrapped), in rad.
    pub theta_rad: f64,
    /// Linear velocity `v`, in m/s.
    pub v_mps: f64,
    /// Angular velocity `w`, in rad/s.
    pub w_radps: f64,
    /// Separation `l_ij` to the leader, in m.
    pub separation_m: f64,
    /// Bearing `psi_ij` in the leader's frame, in rad.
    pub bearing_rad: f64,
}

/// "No robot" in a robot-id field.
pub const NO_ROBOT: u32 = u32::MAX;

/// Flag of [`FrameHeader::flags`]: the run is over; agents exit.
pub const FRAME_STOP: u32 = 1;

/// The header of one tick's measurement frame, published by the plant as the sample's user
/// header; the payload is a slice of [`RobotMeasurement`]s in which entry `i` is robot id `i`,
/// as long as the run's [`Capacity::robots`](crate::Capacity) (ids 0 to that less one).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::FrameHeader")]
pub struct FrameHeader {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k = k h`, in s.
    pub t_s: f64,
    /// [`FRAME_STOP`] or 0.
    pub flags: u32,
    /// Number of active robots.
    pub active_robots: u32,
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<RobotMeasurement>() == 80 && align_of::<RobotMeasurement>() == 8);
    assert!(size_of::<FrameHeader>() == 24 && align_of::<FrameHeader>() == 8);
};
