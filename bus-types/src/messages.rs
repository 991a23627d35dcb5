//! The payloads. Units are in the field docs; angles in rad.

use iceoryx2::prelude::ZeroCopySend;

use crate::MAX_ROBOTS;

/// What the plant measures of one robot at tick `k` (SPEC section 1, Sensors).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::RobotMeasurement")]
pub struct RobotMeasurement {
    /// 1 if the robot is in the simulation at this tick, 0 for an empty slot.
    pub active: u32,
    /// 1 if `separation_m` and `bearing_rad` hold the sensing of a leader, else 0.
    pub has_leader: u32,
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

/// Flag of [`MeasurementFrame::flags`]: the run is over; agents exit.
pub const FRAME_STOP: u32 = 1;

/// One tick's measurements of every robot, published by the plant; slot `i` is robot id `i`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::MeasurementFrame")]
pub struct MeasurementFrame {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k = k h`, in s.
    pub t_s: f64,
    /// [`FRAME_STOP`] or 0.
    pub flags: u32,
    /// Number of active robots.
    pub active_robots: u32,
    /// One slot per robot id.
    pub robots: [RobotMeasurement; MAX_ROBOTS],
}

impl Default for MeasurementFrame {
    fn default() -> Self {
        Self {
            tick: 0,
            t_s: 0.0,
            flags: 0,
            active_robots: 0,
            robots: [RobotMeasurement::default(); MAX_ROBOTS],
        }
    }
}

/// What a robot shares with its followers at tick `k` over the wireless link (Assumptions 2-3):
/// its own measured `v, w, theta`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::LinkShare")]
pub struct LinkShare {
    /// Tick `k`.
    pub tick: u64,
    /// The sharing robot's id.
    pub robot: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// Measured `v`, in m/s.
    pub v_mps: f64,
    /// Measured `w`, in rad/s.
    pub w_radps: f64,
    /// Measured `theta` (unwrapped), in rad.
    pub theta_rad: f64,
}

/// Kind of a [`Command`] sample.
pub mod command_kind {
    /// The voltages of tick `tick`.
    pub const VOLTAGES: u32 = 0;
    /// "I am ready": the agent's ports exist; repeated until the robot is in a frame.
    pub const HELLO: u32 = 1;
}

/// An agent's answer to a tick: the voltages `u_k` and the controller's diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Command")]
pub struct Command {
    /// Tick `k` this answers (unused for a hello).
    pub tick: u64,
    /// The robot's id.
    pub robot: u32,
    /// One of [`command_kind`].
    pub kind: u32,
    /// Process id of the agent.
    pub pid: u32,
    /// [`crate::SCHEMA_VERSION`] of the agent.
    pub schema: u32,
    /// `u_r`, right motor voltage, in V.
    pub u_r_v: f64,
    /// `u_l`, left motor voltage, in V.
    pub u_l_v: f64,
    /// The controller's errors `e1, e2, e3` (m, m, rad).
    pub e: [f64; 3],
    /// `V_c = [v_c; w_c]`, in m/s and rad/s.
    pub vc: [f64; 2],
    /// `|W1_hat|_2`.
    pub w1_norm: f64,
    /// `|W2_hat|_2`.
    pub w2_norm: f64,
    /// `rho_hat`.
    pub rho_hat: f64,
}

/// Kind of a [`PlantControl`] message.
pub mod control_kind {
    /// Run every tick up to and including `tick` (`u64::MAX`: no limit); used for pacing.
    pub const RUN_UNTIL: u32 = 0;
    /// Stop at the next tick boundary: flush the log, tell the agents, exit.
    pub const STOP: u32 = 1;
}

/// Orchestrator to plant.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantControl")]
pub struct PlantControl {
    /// One of [`control_kind`].
    pub kind: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// Tick argument of the kind.
    pub tick: u64,
}

/// Phase of a [`PlantStatus`].
pub mod phase {
    /// Waiting for every agent's hello.
    pub const STARTING: u32 = 0;
    /// Ticking.
    pub const RUNNING: u32 = 1;
    /// Every tick done, log flushed.
    pub const FINISHED: u32 = 2;
    /// Stopped on request before the end, log flushed.
    pub const STOPPED: u32 = 3;
    /// A robot sent no command within the tick timeout; `robot` names it, log flushed.
    pub const TIMED_OUT: u32 = 4;
    /// The plant failed otherwise (see its stderr), log flushed as far as possible.
    pub const FAILED: u32 = 5;
}

/// Plant to orchestrator: where the run is.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantStatus")]
pub struct PlantStatus {
    /// The tick being worked on (measurements published, commands awaited or done).
    pub tick: u64,
    /// One of [`phase`].
    pub phase: u32,
    /// For [`phase::TIMED_OUT`], the first robot that did not answer.
    pub robot: u32,
    /// Active robots.
    pub active_robots: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<RobotMeasurement>() == 64 && align_of::<RobotMeasurement>() == 8);
    assert!(size_of::<MeasurementFrame>() == 24 + 64 * MAX_ROBOTS);
    assert!(size_of::<LinkShare>() == 40);
    assert!(size_of::<Command>() == 104);
    assert!(size_of::<PlantControl>() == 16);
    assert!(size_of::<PlantStatus>() == 24);
};
