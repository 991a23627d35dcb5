//! Host to orchestrator: what a host's `formation-host serve` daemon reports of the simulation it
//! runs, as JSON on zenoh to the bridge, which passes each on to the orchestrator as a JSON line
//! on its stdout. The trust model is [`crate::orchestrator_to_host`]'s.

use serde::{Deserialize, Serialize};

/// Daemon to bridge, on the run's `report` key; the bridge passes each on to the orchestrator
/// as a JSON line on its stdout.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Report {
    /// The host took the simulation: its services exist and its agents were started.
    Ready {
        /// The simulation's name on the host (`{sim}.{host}`).
        local_sim: String,
    },
    /// The host will not run the simulation (another schema, the name in use, a program it
    /// does not declare, a limit, a bad scenario); the text says why.
    Refused {
        /// The reason, naming the host.
        reason: String,
    },
    /// An agent was started.
    Started {
        /// Its robot.
        robot: u32,
        /// Its process id on the host.
        pid: u32,
    },
    /// An agent could not be started.
    Failed {
        /// Its robot.
        robot: u32,
        /// Why.
        reason: String,
    },
    /// An agent exited.
    Exited {
        /// Its robot.
        robot: u32,
        /// Its process id on the host.
        pid: u32,
        /// Its raw wait status (`ExitStatusExt::into_raw`).
        status: i32,
    },
    /// Every agent of the simulation is gone and its services were removed on the host.
    Done,
}
