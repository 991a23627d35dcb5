//! Every service and node name of a simulation, built here and nowhere else.

use std::fmt::Display;

/// Prefix of every name of this project on the bus.
pub const PREFIX: &str = "formation";

/// The names of one simulation's services, from its `--sim` name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    sim: String,
}

/// Checks a `--sim` name: 1 to 64 ASCII letters, digits, `-`, `_` or `.`, so that every
/// service name built from it is valid and no simulation's names are a prefix of another's.
pub fn check_sim_name(sim: &str) -> Result<String, String> {
    let ok = (1..=64).contains(&sim.len())
        && sim
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'));
    if ok {
        Ok(sim.to_string())
    } else {
        Err(format!(
            "`{sim}` is not a simulation name: use 1 to 64 letters, digits, `-`, `_` or `.`"
        ))
    }
}

impl ServiceNames {
    /// The names of simulation `sim` (the `--sim` flag, default `formation`).
    pub fn new(sim: &str) -> Self {
        Self {
            sim: sim.to_string(),
        }
    }

    /// The simulation name.
    pub fn sim(&self) -> &str {
        &self.sim
    }

    fn name(&self, what: &str) -> String {
        format!("{PREFIX}/{}/{what}", self.sim)
    }

    /// Plant to agents: the measurement frame ([`crate::FrameHeader`] and a slice of
    /// [`crate::RobotMeasurement`], pub-sub) and its wake-up (event).
    pub fn measurements(&self) -> String {
        self.name("measurements")
    }

    /// Agents to plant: [`crate::Command`] (pub-sub) and its wake-up (event).
    pub fn commands(&self) -> String {
        self.name("commands")
    }

    /// Robot `id` to its followers: [`crate::Share`] (pub-sub) and its wake-up (event).
    pub fn share(&self, id: u32) -> String {
        self.share_of(id)
    }

    /// [`Self::share`] of any id text (`{id}` gives the pattern).
    pub(crate) fn share_of(&self, id: impl Display) -> String {
        self.name(&format!("robot/{id}/share"))
    }

    /// Orchestrator to plant: [`crate::PlantControl`] (pub-sub) and its wake-up (event).
    pub fn control(&self) -> String {
        self.name("control")
    }

    /// Plant to orchestrator: [`crate::PlantStatus`] (pub-sub).
    pub fn status(&self) -> String {
        self.name("status")
    }

    /// Plant to orchestrator: [`crate::PlantEvent`] (pub-sub).
    pub fn events(&self) -> String {
        self.name("events")
    }

    /// Tools to orchestrator: [`crate::Request`] (pub-sub).
    pub fn requests(&self) -> String {
        self.name("requests")
    }

    /// Orchestrator to tools: [`crate::Reply`] (pub-sub).
    pub fn replies(&self) -> String {
        self.name("replies")
    }

    /// Orchestrator to the agent processes of groups: [`crate::GroupJoin`] (pub-sub), a joiner
    /// to host (`add-follower --into-group`).
    pub fn group_joins(&self) -> String {
        self.name("group-joins")
    }

    /// Node name of a tool process (`add-follower`, `remove`).
    pub fn tool_node(&self, pid: u32) -> String {
        self.tool_node_of(pid)
    }

    /// [`Self::tool_node`] of any pid text.
    pub(crate) fn tool_node_of(&self, pid: impl Display) -> String {
        self.name(&format!("tool/{pid}"))
    }

    /// Node name of a viewer (`orchestrator view --sim`), a read-only subscriber of the
    /// measurements.
    pub fn view_node(&self, pid: u32) -> String {
        self.view_node_of(pid)
    }

    /// [`Self::view_node`] of any pid text.
    pub(crate) fn view_node_of(&self, pid: impl Display) -> String {
        self.name(&format!("view/{pid}"))
    }

    /// Node name of the orchestrator.
    pub fn orchestrator_node(&self) -> String {
        self.name("orchestrator")
    }

    /// Node name of the plant.
    pub fn plant_node(&self) -> String {
        self.name("plant")
    }

    /// Node name of robot `id`'s agent.
    pub fn agent_node(&self, id: u32) -> String {
        self.agent_node_of(id)
    }

    /// Node name of the bridge (`formation-host bridge`) that relays the robots of host `host`.
    pub fn bridge_node(&self, host: &str) -> String {
        self.bridge_node_of(host)
    }

    /// [`Self::bridge_node`] of any host text.
    pub(crate) fn bridge_node_of(&self, host: impl Display) -> String {
        self.name(&format!("bridge/{host}"))
    }

    /// Node name of the host daemon (`formation-host serve`) in the simulation it runs on its
    /// own host (there the simulation is named [`Self::on_host`]).
    pub fn host_node(&self) -> String {
        self.name("host")
    }

    /// The name, on host `host`, of simulation `sim`'s part that runs there: `{sim}.{host}`, so
    /// that it cannot collide with the simulation itself when both hosts share one machine.
    pub fn on_host(&self, host: &str) -> Result<ServiceNames, String> {
        check_sim_name(&format!("{}.{host}", self.sim)).map(|s| ServiceNames::new(&s))
    }

    /// [`Self::agent_node`] of any id text.
    pub(crate) fn agent_node_of(&self, id: impl Display) -> String {
        self.name(&format!("robot/{id}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_scoped_by_simulation() {
        let a = ServiceNames::new("a");
        let b = ServiceNames::new("b");
        assert_eq!(a.share(3), "formation/a/robot/3/share");
        assert_ne!(a.measurements(), b.measurements());
    }
}
