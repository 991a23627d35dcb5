//! The control messages between a bridge and a daemon (JSON on zenoh), and between the
//! orchestrator and its bridge (JSON lines on the bridge's stdin and stdout). The lockstep's own
//! bytes never go through here: see [`crate::wire`].

use serde::{Deserialize, Serialize};

/// Bridge to daemon, on [`crate::keys::Keys::open`]: run these robots of simulation `sim`.
/// Sent again every half second until the daemon reports; a daemon that runs `sim` with this
/// `nonce` already ignores the repeats.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Open {
    /// The simulation name on the plant's host.
    pub sim: String,
    /// Identifies this bridge's request among repeats and later runs of the same name.
    pub nonce: u64,
    /// The bridge's `bus_types::SCHEMA_VERSION`.
    pub schema: u32,
    /// The bridge's [`crate::wire::fingerprint`].
    pub fingerprint: u64,
    /// The resolved scenario (the run's `scenario.toml`), as text.
    pub scenario: String,
    /// The robots whose agents the daemon starts.
    pub robots: Vec<u32>,
}

/// How the host's part of a simulation starts a follower that joins at run time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Join {
    /// The new robot's id.
    pub robot: u32,
    /// Its leader.
    pub leader: u32,
    /// Desired separation, in m.
    pub separation_m: f64,
    /// Desired bearing, in degrees.
    pub bearing_deg: f64,
    /// Its own agent program and arguments; `None` for the built-in agent.
    pub command: Option<Vec<String>>,
}

/// Bridge to daemon, on [`crate::keys::Keys::control`]; also what the orchestrator writes on the
/// bridge's stdin (one JSON object a line).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// Start a joining follower's agent.
    Join(Join),
    /// Send `signal` to the agent of `robot` with process id `pid` (its process group).
    Signal {
        /// The robot.
        robot: u32,
        /// Its agent's pid on the host.
        pid: u32,
        /// The signal number.
        signal: i32,
    },
    /// The run is over: stop what is left of it and remove its services.
    End,
}

/// Daemon to bridge, on [`crate::keys::Keys::report`]; the bridge passes each on to the
/// orchestrator as a JSON line on its stdout.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Report {
    /// The host took the simulation: its services exist and its agents were started.
    Ready {
        /// The simulation's name on the host (`{sim}.{host}`).
        local_sim: String,
    },
    /// The host will not run the simulation (another schema, the name in use, a bad
    /// scenario); the text says why.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_json_line() {
        let c = Control::Signal {
            robot: 2,
            pid: 77,
            signal: 15,
        };
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(text, r#"{"signal":{"robot":2,"pid":77,"signal":15}}"#);
        assert_eq!(serde_json::from_str::<Control>(&text).unwrap(), c);
        let r = serde_json::to_string(&Report::Done).unwrap();
        assert_eq!(r, r#""done""#);
    }
}
