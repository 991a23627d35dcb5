//! Orchestrator to host: the control messages of robots on other hosts, from the orchestrator to
//! its `formation-host bridge` (JSON lines on the bridge's stdin) and on from the bridge to a
//! host's `formation-host serve` daemon (JSON on zenoh); the answers are
//! [`crate::host_to_orchestrator`]'s. Every side that writes or reads them uses these types. The
//! lockstep's own bytes never go through here: they are the bus's `#[repr(C)]` messages, copied
//! as they are.
//!
//! Trust (docs/protocol.md, "Trust between hosts"): the link is mutual TLS with the two
//! certificates of one pairing, and the daemon's zenoh access control lets only the
//! orchestrator's certificate open simulations and send frames, shares and control. Within
//! that, every zenoh message of a run carries a per-run [`RunSecrets`] tag as its attachment, so
//! that even a peer with the pairing's credentials that is not the run's bridge (or daemon) is
//! ignored and counted. A program is never named over the network: a robot or a joiner asks for
//! one of the programs its host declares, by [`ProgramName`].

use serde::{Deserialize, Serialize};

/// The name of the program that runs the built-in `agent`, which every host offers.
pub const BUILTIN_PROGRAM: &str = "builtin";

/// Longest [`Open`] a daemon reads, in bytes (the scenario text is most of it): checked before
/// parsing. A scenario of the bus's [`crate::MAX_ROBOTS`] robots with every field written out
/// is about 40 KB.
pub const MAX_OPEN_BYTES: usize = 1 << 20;

/// Longest control message (a join, a signal, the end) a daemon reads, in bytes.
pub const MAX_CONTROL_BYTES: usize = 4096;

/// A declared program's name: 1 to 32 ASCII letters, digits, `-` or `_`.
pub type ProgramName = String;

/// Checks a name that becomes part of zenoh keys, node names or a program's lookup: 1 to 32
/// ASCII letters, digits, `-` or `_`; `what` names it in the refusal ("a host name").
fn check_name(name: &str, what: &str) -> Result<String, String> {
    let ok = (1..=32).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_'));
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!(
            "`{name}` is not {what}: use 1 to 32 letters, digits, `-` or `_`"
        ))
    }
}

/// Checks a program name as hosts declare and robots ask for them.
pub fn check_program_name(name: &str) -> Result<ProgramName, String> {
    check_name(name, "a program name")
}

/// Checks a host name (`serve --name`, `--remote ID@HOST`): it becomes part of zenoh keys,
/// simulation names and node names.
pub fn check_host_name(host: &str) -> Result<String, String> {
    check_name(host, "a host name")
}

/// The per-run tags of one simulation on one host, chosen at random by its bridge (128 bits
/// each, 32 lowercase hex digits) and sent only in its [`Open`], which only the host's daemon
/// can read (zenoh access control).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct RunSecrets {
    /// The attachment of every message the bridge sends for the run (frames, shares, control).
    pub bridge: String,
    /// The attachment of every message the daemon sends for the run (reports, commands,
    /// shares).
    pub host: String,
    /// The last chunk of the bridge's liveliness key for the run: the daemon watches this one
    /// key, so another peer's token cannot make it think the bridge came or went.
    pub liveliness: String,
}

impl RunSecrets {
    /// Whether each tag is 32 lowercase hex digits.
    pub fn well_formed(&self) -> bool {
        [&self.bridge, &self.host, &self.liveliness]
            .iter()
            .all(|t| t.len() == 32 && t.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f')))
    }
}

/// Bridge to daemon, on the host's `open` key: run these robots of simulation `sim`.
/// Sent again every half second until the daemon reports; a daemon that runs `sim` with this
/// `nonce` already ignores the repeats.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Open {
    /// The simulation name on the plant's host.
    pub sim: String,
    /// Identifies this bridge's request among repeats and later runs of the same name.
    pub nonce: u64,
    /// The bridge's `bus_types::SCHEMA_VERSION`.
    pub schema: u32,
    /// The bridge's layout fingerprint (`formation_hosts::wire::fingerprint`).
    pub fingerprint: u64,
    /// The resolved scenario (the run's `scenario.toml`), as text. A robot of the host names the
    /// program that runs it by `agent = { program = "NAME" }` (none: the built-in agent); the
    /// daemon never runs an `agent.command` or sets an `agent.env` it receives.
    pub scenario: String,
    /// The robots whose agents the daemon starts.
    pub robots: Vec<u32>,
    /// Robot ids the simulation's bus holds (`spawn --max-robots`): every frame has this many
    /// entries, and the daemon's bus for the simulation is sized for them (at most
    /// [`crate::MAX_ROBOTS`]).
    pub max_robots: u32,
    /// The run's tags.
    pub secrets: RunSecrets,
}

/// How the host's part of a simulation starts a follower that joins at run time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Join {
    /// The new robot's id.
    pub robot: u32,
    /// Its leader.
    pub leader: u32,
    /// Desired separation, in m.
    pub separation_m: f64,
    /// Desired bearing, in degrees.
    pub bearing_deg: f64,
    /// One of the programs the host declares; `None` for the built-in agent.
    pub program: Option<ProgramName>,
}

impl Join {
    /// The new robot's slot.
    pub fn slot(&self) -> crate::JoinSlot {
        crate::JoinSlot {
            leader: self.leader,
            separation_m: self.separation_m,
            bearing_deg: self.bearing_deg,
        }
    }
}

/// Bridge to daemon, on the run's `control` key; also what the orchestrator writes on the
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn program_names_are_checked() {
        assert!(check_program_name("paper-py").is_ok());
        assert!(check_program_name(BUILTIN_PROGRAM).is_ok());
        for bad in ["", "/bin/sh", "a b", "../x", &"x".repeat(33)] {
            assert!(check_program_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn secrets_are_checked_for_form() {
        let good = RunSecrets {
            bridge: "0".repeat(32),
            host: "a".repeat(32),
            liveliness: "f".repeat(32),
        };
        assert!(good.well_formed());
        for bad in ["", "A", "g", "/"] {
            let s = RunSecrets {
                host: format!("{}{bad}", "0".repeat(31)),
                ..good.clone()
            };
            assert!(!s.well_formed(), "{bad}");
        }
    }
}
