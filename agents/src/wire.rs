//! A controller's answer as the bus command the plant reads (`bus_types::Command`), shared by
//! the agent process and the socket baseline.

use bus_types::messages::command_kind;
use bus_types::{Command, SCHEMA_VERSION};

use crate::controller::ControlOutput;

/// The command of robot `robot` for tick `tick`; `heard` is the tick of the leader's share a
/// follower used (see [`crate::link`]).
pub fn command_of(tick: u64, robot: u32, out: &ControlOutput, heard: Option<u64>) -> Command {
    let d = &out.diagnostics;
    Command {
        tick,
        robot,
        kind: command_kind::VOLTAGES,
        pid: std::process::id(),
        schema: SCHEMA_VERSION,
        u_r_v: out.u[0],
        u_l_v: out.u[1],
        e: d.e,
        vc: d.vc,
        w1_norm: d.w1_norm,
        w2_norm: d.w2_norm,
        rho_hat: d.rho_hat,
        heard_tick: heard.unwrap_or(bus_types::NO_TICK),
    }
}
