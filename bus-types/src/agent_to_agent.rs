//! Agent to agents: what a robot shares with its followers each tick, over the wireless link.

use iceoryx2::prelude::ZeroCopySend;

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

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<Share>() == 96);
