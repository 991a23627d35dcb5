//! The payloads. Units are in the field docs; angles in rad.

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::ReplyStatus;
use crate::MAX_ROBOTS;

/// What the plant measures of one robot at tick `k` (SPEC section 1, Sensors).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::RobotMeasurement")]
pub struct RobotMeasurement {
    /// 1 if the robot is in the simulation at this tick, 0 for an empty slot (all of whose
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
    /// plant heard first. An agent of another pid that finds its robot's slot active with this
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
/// its own measured `v, w, theta`, and the newest sample of the formation root's reference it
/// has (the root's own; a follower relays the one it heard last: one hop per tick). The paper's
/// law ignores the sample; the trail law keeps its slot along it.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Share")]
pub struct Share {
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
    /// 1 if the `*_r` fields hold a sample of the root's reference, else 0 (and they are 0).
    pub has_reference: u32,
    /// Explicit padding, 0.
    pub _pad2: u32,
    /// The tick `k'` of the reference sample (at most `tick`).
    pub ref_tick: u64,
    /// `x_r(t_k')`, in m.
    pub x_r_m: f64,
    /// `y_r(t_k')`, in m.
    pub y_r_m: f64,
    /// `theta_r(t_k')` (unwrapped), in rad.
    pub theta_r_rad: f64,
    /// `v_r(t_k')`, in m/s.
    pub v_r_mps: f64,
    /// `w_r(t_k')`, in rad/s.
    pub w_r_radps: f64,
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
    /// A [`CommandKind`](crate::codes::CommandKind).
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
    /// For a follower, the tick its leader sent the share it used at tick `tick` (older than
    /// `tick` over a delayed or lossy link); [`NO_TICK`] when it has heard none yet, or for a
    /// robot without a leader.
    pub heard_tick: u64,
    /// Which diagnostics the law reports: [`HAS_E`], [`HAS_VC`], [`HAS_ADAPTATION`] or'd; the
    /// fields of the others are 0 and logged as empty cells.
    pub diagnostics: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
}

/// Flag of [`Command::diagnostics`]: `e` holds the law's errors.
pub const HAS_E: u32 = 1;
/// Flag of [`Command::diagnostics`]: `vc` holds the velocity command.
pub const HAS_VC: u32 = 2;
/// Flag of [`Command::diagnostics`]: `w1_norm`, `w2_norm`, `rho_hat` hold adaptive estimates.
pub const HAS_ADAPTATION: u32 = 4;
/// Flag of [`Command::diagnostics`]: the law warns that the sensed separation differs from
/// its slot's by more than the scenario's threshold (the trail law; logged in `events.csv`).
pub const WARN_SEPARATION: u32 = 8;

/// "No tick" in a tick field.
pub const NO_TICK: u64 = u64::MAX;

/// Orchestrator to plant.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantControl")]
pub struct PlantControl {
    /// A [`ControlKind`](crate::codes::ControlKind).
    pub kind: u32,
    /// The robot of ADD_ROBOT / REMOVE_ROBOT.
    pub robot: u32,
    /// Tick argument of RUN_UNTIL.
    pub tick: u64,
    /// ADD_ROBOT: the leader.
    pub leader: u32,
    /// ADD_ROBOT: 1 if `pose` is given, else the plant starts the body 1 m behind its slot.
    pub has_pose: u32,
    /// ADD_ROBOT: desired separation `l_d`, in m.
    pub separation_m: f64,
    /// ADD_ROBOT: desired bearing `psi_d`, in rad.
    pub bearing_rad: f64,
    /// ADD_ROBOT: initial `x, y` (m) and `theta` (rad) when `has_pose`.
    pub pose: [f64; 3],
    /// ADD_ROBOT: friction `mu1..mu4`.
    pub friction: [f64; 4],
    /// REMOVE_ROBOT: 1 to hand the robot's followers to its leader.
    pub reassign: u32,
    /// ADD_ROBOT: the process id of the agent started for the robot: only its hello admits the
    /// robot (0: the first hello heard).
    pub pid: u32,
}

/// Plant to orchestrator: a change of membership, at a tick boundary.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantEvent")]
pub struct PlantEvent {
    /// An [`EventKind`](crate::codes::EventKind).
    pub kind: u32,
    /// The robot.
    pub robot: u32,
    /// The tick boundary.
    pub tick: u64,
    /// JOINED: its leader; RELINKED: the new leader; else [`NO_ROBOT`].
    pub leader: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
}

/// A tool (`orchestrator add-follower`, `orchestrator remove`) to the running orchestrator.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Request")]
pub struct Request {
    /// Matches the reply to the request.
    pub nonce: u64,
    /// A [`RequestKind`](crate::codes::RequestKind).
    pub kind: u32,
    /// REMOVE: the robot.
    pub robot: u32,
    /// ADD_FOLLOWER: the leader.
    pub leader: u32,
    /// ADD_FOLLOWER: 1 if `pose` is given.
    pub has_pose: u32,
    /// ADD_FOLLOWER: desired separation, in m.
    pub separation_m: f64,
    /// ADD_FOLLOWER: desired bearing, in **degrees**.
    pub bearing_deg: f64,
    /// ADD_FOLLOWER: initial `x, y` (m) and `theta` (**degrees**).
    pub pose: [f64; 3],
    /// REMOVE: 1 to hand the robot's followers to its leader.
    pub reassign: u32,
    /// ADD_FOLLOWER: length of `command`, 0 for the built-in agent.
    pub command_len: u32,
    /// ADD_FOLLOWER: the joiner's own agent process, its program and arguments each ended by a
    /// NUL byte, UTF-8.
    pub command: [u8; REQUEST_COMMAND],
    /// ADD_FOLLOWER: the host whose daemon runs the joiner's agent (README, "Robots on other
    /// hosts"), UTF-8, NUL-padded; all zeros for the orchestrator's own host.
    pub host: [u8; REQUEST_HOST],
}

impl Default for Request {
    fn default() -> Self {
        Self {
            nonce: 0,
            kind: 0,
            robot: 0,
            leader: 0,
            has_pose: 0,
            separation_m: 0.0,
            bearing_deg: 0.0,
            pose: [0.0; 3],
            reassign: 0,
            command_len: 0,
            command: [0; REQUEST_COMMAND],
            host: [0; REQUEST_HOST],
        }
    }
}

/// Longest agent command of a [`Request`], in bytes.
pub const REQUEST_COMMAND: usize = 1024;

/// Longest host name of a [`Request`], in bytes.
pub const REQUEST_HOST: usize = 32;

impl Request {
    /// Sets the joiner's agent command; `None` if it does not fit in [`REQUEST_COMMAND`] bytes
    /// or an argument holds a NUL byte.
    pub fn with_command(mut self, argv: &[String]) -> Option<Self> {
        let mut at = 0;
        for a in argv {
            let b = a.as_bytes();
            if b.contains(&0) || at + b.len() + 1 > REQUEST_COMMAND {
                return None;
            }
            self.command[at..at + b.len()].copy_from_slice(b);
            at += b.len() + 1;
        }
        self.command_len = at as u32;
        Some(self)
    }

    /// Sets the host that runs the joiner's agent; `None` if the name does not fit in
    /// [`REQUEST_HOST`] bytes or holds a NUL byte.
    pub fn with_host(mut self, host: &str) -> Option<Self> {
        let b = host.as_bytes();
        if b.len() > REQUEST_HOST || b.contains(&0) {
            return None;
        }
        self.host = [0; REQUEST_HOST];
        self.host[..b.len()].copy_from_slice(b);
        Some(self)
    }

    /// The host that runs the joiner's agent, if another than the orchestrator's (and readable).
    pub fn host(&self) -> Option<String> {
        let n = self
            .host
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(REQUEST_HOST);
        let text = std::str::from_utf8(&self.host[..n]).ok()?;
        (!text.is_empty()).then(|| text.to_string())
    }

    /// The joiner's agent command, if one was given (and is readable).
    pub fn command(&self) -> Option<Vec<String>> {
        let n = (self.command_len as usize).min(REQUEST_COMMAND);
        if n == 0 {
            return None;
        }
        let text = std::str::from_utf8(&self.command[..n]).ok()?;
        Some(
            text.strip_suffix('\0')?
                .split('\0')
                .map(str::to_string)
                .collect(),
        )
    }
}

/// Longest [`Reply`] message, in bytes.
pub const REPLY_TEXT: usize = 240;

/// The orchestrator's answer to a [`Request`].
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Reply")]
pub struct Reply {
    /// The request's nonce.
    pub nonce: u64,
    /// The tick at which it took effect.
    pub tick: u64,
    /// A [`ReplyStatus`](crate::codes::ReplyStatus).
    pub status: u32,
    /// The robot concerned (the new id for ADD_FOLLOWER).
    pub robot: u32,
    /// Length of `text`.
    pub text_len: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// A message for the user, UTF-8.
    pub text: [u8; REPLY_TEXT],
}

impl Reply {
    /// A reply with `text` (cut at [`REPLY_TEXT`] bytes, on a character boundary).
    pub fn new(nonce: u64, status: ReplyStatus, robot: u32, tick: u64, text: &str) -> Self {
        let mut end = text.len().min(REPLY_TEXT);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut buf = [0u8; REPLY_TEXT];
        buf[..end].copy_from_slice(&text.as_bytes()[..end]);
        Self {
            nonce,
            tick,
            status: status.as_u32(),
            robot,
            text_len: end as u32,
            _pad: 0,
            text: buf,
        }
    }

    /// The message.
    pub fn text(&self) -> &str {
        let n = (self.text_len as usize).min(REPLY_TEXT);
        std::str::from_utf8(&self.text[..n]).unwrap_or("(unreadable reply)")
    }
}

/// Plant to orchestrator: where the run is.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantStatus")]
pub struct PlantStatus {
    /// The tick being worked on (measurements published, commands awaited or done).
    pub tick: u64,
    /// A [`Phase`](crate::codes::Phase).
    pub phase: u32,
    /// For [`Phase::TimedOut`](crate::codes::Phase::TimedOut), the first robot that did not answer.
    pub robot: u32,
    /// Active robots.
    pub active_robots: u32,
    /// For a numerical fault ([`Phase::Failed`](crate::codes::Phase::Failed) at tick `tick`, robot `robot`): the quantity's
    /// code (`plant::Quantity::code`, 1 to 8); 0 for none.
    pub fault_quantity: u32,
    /// The faulty value.
    pub fault_value: f64,
    /// The bound it broke; NaN for a non-finite value.
    pub fault_bound: f64,
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<RobotMeasurement>() == 80 && align_of::<RobotMeasurement>() == 8);
    assert!(size_of::<MeasurementFrame>() == 24 + 80 * MAX_ROBOTS);
    assert!(size_of::<Share>() == 96);
    assert!(size_of::<Command>() == 120);
    assert!(size_of::<PlantControl>() == 104);
    assert!(size_of::<PlantEvent>() == 24);
    assert!(size_of::<Request>() == 72 + REQUEST_COMMAND + REQUEST_HOST);
    assert!(size_of::<Reply>() == 32 + REPLY_TEXT);
    assert!(size_of::<PlantStatus>() == 40);
};
