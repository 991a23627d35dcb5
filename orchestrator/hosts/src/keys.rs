//! Every zenoh key expression of the bridge, built here and nowhere else.
//!
//! The keys a daemon answers on carry no schema, so that a bridge of another schema still finds
//! it and is refused by name; the data keys carry the schema and the simulation, so that two
//! schemas or two simulations never read each other's bytes.

use bus_types::SCHEMA_VERSION;

/// Prefix of every key of this project on zenoh.
pub const PREFIX: &str = "formation";

/// Checks a host name: 1 to 32 ASCII letters, digits, `-` or `_` (it becomes part of zenoh keys,
/// simulation names and node names).
pub fn check_host_name(host: &str) -> Result<String, String> {
    let ok = (1..=32).contains(&host.len())
        && host
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_'));
    if ok {
        Ok(host.to_string())
    } else {
        Err(format!(
            "`{host}` is not a host name: use 1 to 32 letters, digits, `-` or `_`"
        ))
    }
}

/// The keys between the bridge of simulation `sim` and the daemon of host `host`.
#[derive(Debug, Clone)]
pub struct Keys {
    host: String,
    sim: String,
}

impl Keys {
    /// The keys of simulation `sim`'s robots on host `host`.
    pub fn new(host: &str, sim: &str) -> Self {
        Self {
            host: host.to_string(),
            sim: sim.to_string(),
        }
    }

    /// Liveliness token of host `host`'s daemon.
    pub fn daemon_token(host: &str) -> String {
        format!("{PREFIX}/host/{host}")
    }

    /// Bridge to daemon: a simulation asks to run robots there ([`crate::proto::Open`], JSON).
    pub fn open(host: &str) -> String {
        format!("{PREFIX}/host/{host}/open")
    }

    fn session(&self, what: &str) -> String {
        format!("{PREFIX}/host/{}/sim/{}/{what}", self.host, self.sim)
    }

    /// Liveliness token of the simulation's bridge.
    pub fn bridge_token(&self) -> String {
        self.session("bridge")
    }

    /// Bridge to daemon: joins, signals, the end ([`crate::proto::Control`], JSON).
    pub fn control(&self) -> String {
        self.session("control")
    }

    /// Daemon to bridge: ready, refused, agents started and exited ([`crate::proto::Report`],
    /// JSON).
    pub fn report(&self) -> String {
        self.session("report")
    }

    fn data(&self, what: &str) -> String {
        format!(
            "{PREFIX}/v{SCHEMA_VERSION}/{}/{}/{what}",
            self.sim, self.host
        )
    }

    /// A to B: every `MeasurementFrame` of the plant.
    pub fn frames(&self) -> String {
        self.data("frames")
    }

    /// B to A: the `Command`s (hellos and voltages) of the host's agents.
    pub fn commands(&self) -> String {
        self.data("commands")
    }

    /// B to A: the `Share`s of the host's robots that a robot elsewhere follows.
    pub fn shares_up(&self) -> String {
        self.data("shares/up")
    }

    /// A to B: the `Share`s of robots elsewhere that a robot of the host follows.
    pub fn shares_down(&self) -> String {
        self.data("shares/down")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names_are_checked() {
        assert!(check_host_name("B").is_ok());
        assert!(check_host_name("robot-7_hw").is_ok());
        for bad in ["", "a/b", "a.b", "*", "a$b", &"x".repeat(33)] {
            assert!(check_host_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn data_keys_carry_schema_simulation_and_host() {
        let k = Keys::new("B", "wedge");
        assert_eq!(
            k.frames(),
            format!("formation/v{SCHEMA_VERSION}/wedge/B/frames")
        );
        assert_eq!(Keys::open("B"), "formation/host/B/open");
        assert_eq!(k.bridge_token(), "formation/host/B/sim/wedge/bridge");
    }
}
