//! Orchestrator to agent: the command line every agent process is started with, whether
//! `spawn` starts it, a host's daemon starts it for a remote robot, or a user starts it by hand.
//! The orchestrator and the daemon write it with [`AgentArgs::command_line`]; the Rust SDK
//! (`agent_runtime`) and the Python package (`formation_agent.cli`) parse it, and their tests
//! parse what this writes. And [`GroupJoin`]: the one bus message to an agent process, a
//! joiner handed to a running group (`add-follower --into-group`).
//!
//! ```
//! use bus_types::{AgentArgs, JoinSlot, WaitMode};
//! let args = AgentArgs {
//!     sim: "formation".into(),
//!     scenario: "out/scenario.toml".into(),
//!     robots: vec![3],
//!     wait: WaitMode::Block,
//!     join: Some(JoinSlot { leader: 1, separation_m: 2.0, bearing_deg: -30.0 }),
//! };
//! assert_eq!(
//!     args.command_line().join(" "),
//!     "--sim formation --scenario out/scenario.toml --robot 3 --wait block \
//!      --leader 1 --separation 2 --bearing-deg -30"
//! );
//! ```

use iceoryx2::prelude::ZeroCopySend;

use crate::WaitMode;

/// The flag naming the simulation (the bus namespace shared with the orchestrator and plant).
pub const SIM_FLAG: &str = "--sim";
/// The flag naming the resolved scenario file (the run's `OUT/scenario.toml`) or a built-in.
pub const SCENARIO_FLAG: &str = "--scenario";
/// The flag with the agent's robot id; repeated, once per robot, for a process that runs a
/// group of robots (`spawn --robots-per-agent`).
pub const ROBOT_FLAG: &str = "--robot";
/// The flag with the run's wait mode ([`WaitMode`]'s text).
pub const WAIT_FLAG: &str = "--wait";
/// The flag with a joining robot's leader id.
pub const LEADER_FLAG: &str = "--leader";
/// The flag with a joining robot's desired separation `l_d`, in m.
pub const SEPARATION_FLAG: &str = "--separation";
/// The flag with a joining robot's desired bearing `psi_d`, in degrees.
pub const BEARING_DEG_FLAG: &str = "--bearing-deg";

/// Every flag of an agent's command line, in the order [`AgentArgs::command_line`] writes them.
pub const AGENT_FLAGS: [&str; 7] = [
    SIM_FLAG,
    SCENARIO_FLAG,
    ROBOT_FLAG,
    WAIT_FLAG,
    LEADER_FLAG,
    SEPARATION_FLAG,
    BEARING_DEG_FLAG,
];

/// Where a robot that joins a running simulation (it is not in the scenario) keeps its place:
/// its leader, the desired separation and the desired bearing in the leader's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JoinSlot {
    /// The leader's id.
    pub leader: u32,
    /// Desired separation `l_d`, in m.
    pub separation_m: f64,
    /// Desired bearing `psi_d`, in degrees.
    pub bearing_deg: f64,
}

/// The arguments of one agent process.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentArgs {
    /// The simulation's name.
    pub sim: String,
    /// The resolved scenario file, or a built-in scenario's name (text: an agent reads it as
    /// either).
    pub scenario: String,
    /// The robots the agent answers for: one, or a group (never empty; a joiner is alone).
    pub robots: Vec<u32>,
    /// How every process of the run waits for samples.
    pub wait: WaitMode,
    /// For a robot that joins a running simulation: its slot.
    pub join: Option<JoinSlot>,
}

impl AgentArgs {
    /// The command line, without the program: `--sim S --scenario F --robot ID --wait MODE`
    /// (`--robot ID` once per robot of a group), and for a joiner `--leader ID --separation M
    /// --bearing-deg DEG`. Numbers are written as Rust's `Display` writes them (the shortest
    /// text that reads back to the same `f64`).
    pub fn command_line(&self) -> Vec<String> {
        let mut line = vec![
            SIM_FLAG.into(),
            self.sim.clone(),
            SCENARIO_FLAG.into(),
            self.scenario.clone(),
        ];
        for id in &self.robots {
            line.extend([ROBOT_FLAG.into(), id.to_string()]);
        }
        line.extend([WAIT_FLAG.into(), self.wait.to_string()]);
        if let Some(j) = self.join {
            line.extend([
                LEADER_FLAG.into(),
                j.leader.to_string(),
                SEPARATION_FLAG.into(),
                j.separation_m.to_string(),
                BEARING_DEG_FLAG.into(),
                j.bearing_deg.to_string(),
            ]);
        }
        line
    }
}

/// Orchestrator to a group's agent process (`add-follower --into-group`): host robot `robot`,
/// a joiner, in this process beside the robots it runs. The process builds its controller from
/// the scenario and this slot (as a joiner's own process does from `--leader --separation
/// --bearing-deg`), opens its share and its leader's at the next tick boundary of its own and
/// says hello for it; the plant admits it as it admits any joiner, on a hello of process `pid`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::GroupJoin")]
pub struct GroupJoin {
    /// The group's process id: every other process ignores the message.
    pub pid: u32,
    /// The joiner's robot id.
    pub robot: u32,
    /// The joiner's leader.
    pub leader: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// Desired separation `l_d`, in m.
    pub separation_m: f64,
    /// Desired bearing `psi_d`, in **degrees** (as `--bearing-deg`).
    pub bearing_deg: f64,
}

impl GroupJoin {
    /// The joiner's slot.
    pub fn slot(&self) -> JoinSlot {
        JoinSlot {
            leader: self.leader,
            separation_m: self.separation_m,
            bearing_deg: self.bearing_deg,
        }
    }
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<GroupJoin>() == 32);
const _: () = assert!(core::mem::align_of::<GroupJoin>() == 8);
