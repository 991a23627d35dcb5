//! Agent to plant: a robot's answer to a tick, its motor voltages and diagnostics. An agent
//! process sends one sample per tick on the commands service: a slice of its robots' commands
//! (or hellos), one entry per robot it runs.

use iceoryx2::prelude::ZeroCopySend;

/// One robot's answer to a tick, an entry of its agent's commands sample: the voltages `u_k` and the controller's diagnostics.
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

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<Command>() == 120);
