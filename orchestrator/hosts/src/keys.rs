//! Every zenoh key expression of the bridge, built here and nowhere else.
//!
//! The keys a daemon answers on carry no schema, so that a bridge of another schema still finds
//! it and is refused by name; the data keys carry the schema and the simulation, so that two
//! schemas or two simulations never read each other's bytes.

use bus_types::SCHEMA_VERSION;

/// Prefix of every key of this project on zenoh.
pub const PREFIX: &str = "formation";

pub use bus_types::orchestrator_to_host::check_host_name;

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

    /// Bridge to daemon: a simulation asks to run robots there ([`bus_types::orchestrator_to_host::Open`], JSON).
    pub fn open(host: &str) -> String {
        format!("{PREFIX}/host/{host}/open")
    }

    fn session(&self, what: &str) -> String {
        format!("{PREFIX}/host/{}/sim/{}/{what}", self.host, self.sim)
    }

    /// Liveliness token of the simulation's bridge: its last chunk is the run's
    /// [`bus_types::orchestrator_to_host::RunSecrets::liveliness`], so no other peer's token matches it.
    pub fn bridge_token(&self, liveliness: &str) -> String {
        format!("{}/{liveliness}", self.session("bridge"))
    }

    /// Every liveliness token of the simulation's bridges (what the daemon watches).
    pub fn bridge_tokens(&self) -> String {
        format!("{}/*", self.session("bridge"))
    }

    /// Bridge to daemon: joins, signals, the end ([`bus_types::orchestrator_to_host::Control`], JSON).
    pub fn control(&self) -> String {
        self.session("control")
    }

    /// Daemon to bridge: ready, refused, agents started and exited ([`bus_types::host_to_orchestrator::Report`],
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

    /// A to B: every measurement frame of the plant (its `FrameHeader`, then its entries).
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

/// The key expressions of every simulation of host `host`, for its access control: what a
/// bridge puts and what a daemon puts.
pub struct Patterns {
    host: String,
}

impl Patterns {
    /// The patterns of host `host`.
    pub fn new(host: &str) -> Self {
        Self {
            host: host.to_string(),
        }
    }

    fn any_sim(&self, what: &str) -> String {
        format!("{PREFIX}/host/{}/sim/*/{what}", self.host)
    }

    fn any_data(&self, what: &str) -> String {
        format!("{PREFIX}/*/*/{}/{what}", self.host)
    }

    /// What a bridge puts: requests, control, frames, shares down.
    pub fn bridge_puts(&self) -> Vec<String> {
        vec![
            Keys::open(&self.host),
            self.any_sim("control"),
            self.any_data("frames"),
            self.any_data("shares/down"),
        ]
    }

    /// What a daemon puts: reports, commands, shares up.
    pub fn daemon_puts(&self) -> Vec<String> {
        vec![
            self.any_sim("report"),
            self.any_data("commands"),
            self.any_data("shares/up"),
        ]
    }

    /// Every bridge's liveliness token.
    pub fn bridge_tokens(&self) -> String {
        self.any_sim("bridge/*")
    }

    /// The daemon's liveliness token.
    pub fn daemon_token(&self) -> String {
        Keys::daemon_token(&self.host)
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
        assert_eq!(
            k.bridge_token("00ff"),
            "formation/host/B/sim/wedge/bridge/00ff"
        );
        let p = Patterns::new("B");
        let ke = |s: &str| zenoh::key_expr::OwnedKeyExpr::new(s.to_string()).unwrap();
        let covers =
            |patterns: &[String], key: &str| patterns.iter().any(|p| ke(p).intersects(&ke(key)));
        for key in [Keys::open("B"), k.control(), k.frames(), k.shares_down()] {
            assert!(covers(&p.bridge_puts(), &key), "{key}");
            assert!(!covers(&p.daemon_puts(), &key), "{key}");
        }
        for key in [k.report(), k.commands(), k.shares_up()] {
            assert!(covers(&p.daemon_puts(), &key), "{key}");
            assert!(!covers(&p.bridge_puts(), &key), "{key}");
        }
        assert!(covers(&[p.bridge_tokens()], &k.bridge_token("ab")));
        assert!(!covers(&[p.bridge_tokens()], &Keys::daemon_token("B")));
    }
}
