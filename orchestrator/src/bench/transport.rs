//! What `bench --transport` names: the [`Transport`] of one row, parsed once from the flag's
//! values, and what each one changes in the run it measures (the robots on the other host,
//! the robots run by the Python agent).

use std::fmt;
use std::str::FromStr;

use anyhow::anyhow;
use scenario::Scenario;

use super::{PYTHON_TRANSPORTS, TRANSPORTS, ZENOH_TRANSPORTS};

/// One transport `bench` measures (its rows are named by [`Transport::name`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    /// The product: the iceoryx2 lockstep through the real `spawn` path.
    Iceoryx2,
    /// The same iceoryx2 lockstep with no maths and no logging ([`super::bare`]).
    Bare,
    /// The same lockstep over Unix domain sockets ([`super::uds`]).
    Uds,
    /// Everything in one process, no IPC: the floor.
    InProcess,
    /// The iceoryx2 lockstep with the last robot run by the Python paper agent.
    Python1,
    /// The iceoryx2 lockstep with every robot run by the Python paper agent.
    PythonAll,
    /// The iceoryx2 lockstep with the last robot's agent on another host over zenoh.
    Zenoh1,
    /// The iceoryx2 lockstep with every robot's agent on another host over zenoh.
    ZenohAll,
}

impl Transport {
    /// Every transport, in the order of [`TRANSPORTS`], [`PYTHON_TRANSPORTS`],
    /// [`ZENOH_TRANSPORTS`].
    pub const ALL: [Transport; 8] = [
        Transport::Iceoryx2,
        Transport::Bare,
        Transport::Uds,
        Transport::InProcess,
        Transport::Python1,
        Transport::PythonAll,
        Transport::Zenoh1,
        Transport::ZenohAll,
    ];

    /// Its name on the command line and in the results.
    pub const fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Bare => "bare",
            Transport::Uds => "uds",
            Transport::InProcess => "in-process",
            Transport::Python1 => "python-1",
            Transport::PythonAll => "python-all",
            Transport::Zenoh1 => "zenoh-1",
            Transport::ZenohAll => "zenoh-all",
        }
    }

    /// Whether its runs have a wait policy (every transport but in-process).
    pub fn waits(self) -> bool {
        self != Transport::InProcess
    }

    /// Whether it runs agents on the bench's other host over zenoh.
    pub fn is_zenoh(self) -> bool {
        matches!(self, Transport::Zenoh1 | Transport::ZenohAll)
    }

    /// The robots of `scenario` that `zenoh-1` (the last) or `zenoh-all` (every one) runs on
    /// the bench's other host, named `host`.
    pub fn remote_robots(self, scenario: &Scenario, host: &str) -> crate::run_config::RemoteSpec {
        let last = scenario.robots.iter().map(|r| r.id).max();
        let ids: Vec<u32> = scenario
            .robots
            .iter()
            .map(|r| r.id)
            .filter(|id| self == Transport::ZenohAll || Some(*id) == last)
            .collect();
        crate::run_config::RemoteSpec {
            hosts: [(host.to_string(), ids)].into_iter().collect(),
            ..Default::default()
        }
    }

    /// `scenario` with the last robot (`python-1`) or every robot (`python-all`) run by the
    /// Python paper agent of `python`.
    pub fn with_python_agents(self, scenario: &Scenario, python: &str) -> Scenario {
        let mut s = scenario.clone();
        let last = s.robots.iter().map(|r| r.id).max();
        for r in &mut s.robots {
            if self == Transport::PythonAll || Some(r.id) == last {
                r.agent = Some(scenario::AgentCommand {
                    command: vec![python.into(), "-m".into(), "formation_agent.paper".into()],
                    program: None,
                    env: Default::default(),
                    dir: None,
                });
            }
        }
        s
    }
}

impl FromStr for Transport {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Transport::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                anyhow!(
                    "unknown transport `{s}` (known: {}, {}, {})",
                    TRANSPORTS.join(", "),
                    PYTHON_TRANSPORTS.join(", "),
                    ZENOH_TRANSPORTS.join(", ")
                )
            })
    }
}

impl fmt::Display for Transport {
    /// Its name, padded as asked (`{:<10}`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_and_others_are_refused_naming_the_known() {
        let names: Vec<&str> = [&TRANSPORTS[..], &PYTHON_TRANSPORTS, &ZENOH_TRANSPORTS].concat();
        assert_eq!(names, Transport::ALL.map(Transport::name));
        for t in Transport::ALL {
            assert_eq!(t.name().parse::<Transport>().unwrap(), t);
        }
        assert_eq!(
            "zenoh".parse::<Transport>().unwrap_err().to_string(),
            "unknown transport `zenoh` (known: iceoryx2, bare, uds, in-process, python-1, python-all, zenoh-1, zenoh-all)"
        );
        assert_eq!(format!("{:<10}|", Transport::Uds), "uds       |");
    }
}
