//! The SDK: a complete agent process around any [`Controller`], in one call.
//!
//! ```no_run
//! use agent_runtime::Robot;
//! # struct MyLaw;
//! # impl MyLaw { fn new(_: &Robot) -> Self { MyLaw } }
//! # impl agents::Controller for MyLaw {
//! #     fn law(&self) -> &'static str { "mine" }
//! #     fn step(&mut self, _: &agents::Observation) -> Result<agents::ControlOutput, agents::ControlError> { unimplemented!() }
//! #     fn save(&self) -> Vec<f64> { Vec::new() }
//! #     fn restore(&mut self, _: &[f64]) -> Result<(), agents::ControlError> { Ok(()) }
//! # }
//! fn main() -> std::process::ExitCode {
//!     agent_runtime::run(|robot| MyLaw::new(robot))
//! }
//! ```
//!
//! The process takes the arguments `spawn` gives every agent (`--sim NAME --scenario FILE
//! --robot ID --wait MODE`, `--robot ID` once per robot for a group of robots, and for a robot
//! that joins a running simulation `--leader ID --separation M --bearing-deg DEG`), loads the
//! resolved scenario, builds a controller per robot, and runs the lockstep (hello, frames,
//! shares, commands) until the plant ends the run, Ctrl-C or SIGTERM; then it exits with an
//! [`AgentExit`] code.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agents::Controller;
use anyhow::Context as _;
use bus_types::codes::AgentExit;
use bus_types::{AgentArgs, JoinSlot, ServiceNames, WaitMode};
use clap::Parser;
use lockstep::Agent;
use plant::Slot;
use scenario::{RobotSpec, Scenario};

/// What a controller is built from: the robot, as the scenario (or a join) describes it, and
/// the whole resolved scenario (step, gains, plant, reference).
#[derive(Debug, Clone, Copy)]
pub struct Robot<'a> {
    /// The robot, with its law's parameters (`spec.controller`).
    pub spec: &'a RobotSpec,
    /// The resolved scenario of the run.
    pub scenario: &'a Scenario,
}

impl Robot<'_> {
    /// The robot's id.
    pub fn id(&self) -> u32 {
        self.spec.id
    }

    /// Its slot (leader, separation, bearing in rad), for a follower.
    pub fn slot(&self) -> Option<Slot> {
        self.spec.slot()
    }

    /// The step `h`, in s.
    pub fn step(&self) -> f64 {
        self.scenario.step
    }

    /// One of the built-in laws (`paper`, `paper-no-nn`, `trail`: `scenario::LAWS`) for this
    /// robot, with the scenario's gains and no parameters of its own: for a law of one's own
    /// that wraps or compares with the paper's.
    pub fn built_in(&self, law: &str) -> Result<Box<dyn Controller>, String> {
        let spec = RobotSpec {
            controller: Some(scenario::ControllerSpec::named(law)),
            ..self.spec.clone()
        };
        scenario::try_build_controller(self.scenario, &spec)
    }

    /// The parameters of its law (`controller = { law = "...", ... }`), empty if none.
    pub fn params(&self) -> toml::Table {
        self.spec
            .controller
            .as_ref()
            .map(|c| c.params.clone())
            .unwrap_or_default()
    }
}

/// Runs a complete agent process for the controllers `make` builds, one per robot the process
/// runs (one, or a group); returns the exit code for `main`.
pub fn run<C: Controller + 'static>(mut make: impl FnMut(&Robot) -> C) -> ExitCode {
    try_run(|robot| Ok(Box::new(make(robot))))
}

/// [`run`] for a controller that may refuse a robot (bad parameters, a role it cannot play):
/// the message is printed naming the robot and the process exits with
/// [`AgentExit::BadInput`].
pub fn try_run(mut make: impl FnMut(&Robot) -> Result<Box<dyn Controller>, String>) -> ExitCode {
    let args = match Args::parse().into_agent_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return AgentExit::BadInput.into();
        }
    };
    let who = crate::ports::robots_text(&args.robots);
    let scenario = match Scenario::load(&args.scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{who}: error: {e}");
            return AgentExit::BadInput.into();
        }
    };
    let mut robots = Vec::with_capacity(args.robots.len());
    for &id in &args.robots {
        let spec = match robot_spec(&args, id, &scenario) {
            Ok(spec) => spec,
            Err(e) => {
                eprintln!("robot {id}: error: {e}");
                return AgentExit::BadInput.into();
            }
        };
        let controller = match make(&Robot {
            spec: &spec,
            scenario: &scenario,
        }) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("robot {id}: error: {e}");
                return AgentExit::BadInput.into();
            }
        };
        robots.push((spec, controller));
    }
    match serve(&args, &scenario, robots, &mut make) {
        Ok(()) => AgentExit::Ok.into(),
        Err(e) if e.downcast_ref::<crate::Refused>().is_some() => {
            eprintln!("{who}: error: {e:#}");
            AgentExit::Refused.into()
        }
        Err(e) => {
            eprintln!("{who}: error: {e:#}");
            AgentExit::Failed.into()
        }
    }
}

/// One robot's agent (or a group's) in the formation co-simulation: each tick it reads its
/// measurements, shares its own v, w, theta with its followers, reads its leader's, and answers
/// the plant with its motor voltages.
///
/// Exit codes: 0 the run ended normally, 1 failed, 2 bad scenario, robot id or law, 3 refused:
/// another process answers for this robot in the running simulation.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Simulation name: the bus namespace shared with the orchestrator and the plant.
    #[arg(long, default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    sim: String,
    /// The resolved scenario (OUT/scenario.toml of the orchestrator) or a built-in name.
    #[arg(long, value_name = "NAME|FILE")]
    scenario: String,
    /// This agent's robot id in the scenario; repeated for a group of robots run by one process.
    #[arg(long, value_name = "ID", required = true)]
    robot: Vec<u32>,
    /// How to wait for samples: block (events) or spin (poll and yield); every process of a
    /// simulation must use the same.
    #[arg(long, default_value = "block")]
    wait: WaitMode,
    /// For a robot that joins a running simulation (not in the scenario): its leader's id.
    #[arg(long, value_name = "ID", requires_all = ["separation", "bearing_deg"])]
    leader: Option<u32>,
    /// For a joining robot: desired separation l_d to the leader, in m.
    #[arg(long, value_name = "M", requires = "leader")]
    separation: Option<f64>,
    /// For a joining robot: desired bearing psi_d in the leader's frame, in degrees.
    #[arg(
        long,
        value_name = "DEG",
        requires = "leader",
        allow_hyphen_values = true
    )]
    bearing_deg: Option<f64>,
}

impl Args {
    /// The protocol's form of the arguments (clap has checked that the join flags come
    /// together); a joiner is one robot, and a robot is named once.
    fn into_agent_args(self) -> Result<AgentArgs, String> {
        let join = match (self.leader, self.separation, self.bearing_deg) {
            (Some(leader), Some(separation_m), Some(bearing_deg)) => Some(JoinSlot {
                leader,
                separation_m,
                bearing_deg,
            }),
            _ => None,
        };
        if join.is_some() && self.robot.len() > 1 {
            return Err("--leader is for one robot that joins, not a group of robots".into());
        }
        let mut seen = std::collections::BTreeSet::new();
        if let Some(twice) = self.robot.iter().find(|id| !seen.insert(**id)) {
            return Err(format!("--robot {twice} is given twice"));
        }
        Ok(AgentArgs {
            sim: self.sim,
            scenario: self.scenario,
            robots: self.robot,
            wait: self.wait,
            join,
        })
    }
}

/// Milliseconds a joining agent waits before it opens its ports (tests only).
const JOIN_DELAY_ENV: &str = "FORMATION_JOIN_DELAY_MS";

/// Robot `id` of this process: one of the scenario's, or a joiner described by `--leader`,
/// `--separation`, `--bearing-deg`.
fn robot_spec(args: &AgentArgs, id: u32, scenario: &Scenario) -> Result<RobotSpec, String> {
    match (scenario.robot(id), args.join) {
        (Some(_), Some(_)) => Err(format!(
            "robot {id} is in the scenario; --leader is only for a robot that joins"
        )),
        (Some(r), None) => Ok(r.clone()),
        (None, Some(join)) => {
            // A joiner's slot, checked as a scenario robot's is (its pose is the plant's).
            let slot = Some((join.separation_m, join.bearing_deg));
            scenario::check_start(&scenario.plant.sanity, None, slot).map_err(|e| e.to_string())?;
            Ok(RobotSpec::joiner(
                id,
                join.leader,
                join.separation_m,
                join.bearing_deg,
            ))
        }
        (None, None) => {
            let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.to_string()).collect();
            Err(format!(
                "{} has no robot {id} (robots: {}); a joining robot needs --leader, --separation and --bearing-deg",
                args.scenario,
                ids.join(", ")
            ))
        }
    }
}

/// What builds a robot's controller: the closure of [`try_run`].
type MakeController<'a> = dyn FnMut(&Robot) -> Result<Box<dyn Controller>, String> + 'a;

/// Runs the robots of this process; a group also takes the joiners the orchestrator hands it
/// (`add-follower --into-group`), whose controllers `make` builds as it builds a joiner's in a
/// process of its own: from the scenario and the join slot.
fn serve(
    args: &AgentArgs,
    scenario: &Scenario,
    robots: Vec<(RobotSpec, Box<dyn Controller>)>,
    make: &mut MakeController<'_>,
) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the SIGINT/SIGTERM handler")?;
    }
    // Fault injection for tests: a joiner that is slow to come up, so that it can be killed in
    // the middle of its handshake.
    if args.join.is_some() {
        if let Some(ms) = std::env::var(JOIN_DELAY_ENV)
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            // In slices: SIGTERM must end the agent within one.
            bus_types::time::sleep_unless(std::time::Duration::from_millis(ms), || {
                stop.load(Ordering::SeqCst)
            });
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
        }
    }
    let agents = robots
        .into_iter()
        .map(|(spec, controller)| (Agent::new(spec.id, controller, scenario.link), spec.leader))
        .collect();
    let mut joiner = |id: u32, slot: JoinSlot| -> Result<Agent, String> {
        let joiner_args = AgentArgs {
            robots: vec![id],
            join: Some(slot),
            ..args.clone()
        };
        let spec = robot_spec(&joiner_args, id, scenario)?;
        let controller = make(&Robot {
            spec: &spec,
            scenario,
        })?;
        Ok(Agent::new(spec.id, controller, scenario.link))
    };
    crate::ports::run_group_on_bus(
        &ServiceNames::new(&args.sim),
        agents,
        args.wait,
        &stop,
        Some(&mut joiner),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A group's command line reads back to its robots, in order; a joiner in a group and a
    /// robot named twice are refused.
    #[test]
    fn the_sdk_reads_a_groups_command_line_and_refuses_what_a_group_cannot_be() {
        let group = AgentArgs {
            sim: "formation".into(),
            scenario: "out/scenario.toml".into(),
            robots: vec![4, 2, 9],
            wait: WaitMode::Block,
            join: None,
        };
        let parse = |line: Vec<String>| {
            Args::try_parse_from(std::iter::once("agent".to_string()).chain(line))
                .unwrap()
                .into_agent_args()
        };
        assert_eq!(parse(group.command_line()), Ok(group.clone()));
        let joiner_group = AgentArgs {
            join: Some(JoinSlot {
                leader: 1,
                separation_m: 1.0,
                bearing_deg: 0.0,
            }),
            ..group.clone()
        };
        assert!(parse(joiner_group.command_line())
            .unwrap_err()
            .contains("not a group"));
        let twice = AgentArgs {
            robots: vec![4, 4],
            ..group
        };
        assert_eq!(
            parse(twice.command_line()),
            Err("--robot 4 is given twice".to_string())
        );
    }

    /// What the orchestrator and the hosts' daemon write ([`AgentArgs::command_line`]) is what
    /// this parser reads back, for a scenario robot and a joiner, in every wait mode.
    #[test]
    fn the_sdk_reads_the_command_line_the_orchestrator_writes() {
        for wait in ["block", "spin", "spin-nap:2000"] {
            for join in [
                None,
                Some(JoinSlot {
                    leader: 2,
                    separation_m: 1.0 / 3.0,
                    bearing_deg: -120.5,
                }),
            ] {
                let written = AgentArgs {
                    sim: "wedge.b-1".into(),
                    scenario: "/tmp/out dir/scenario.toml".into(),
                    robots: vec![7],
                    wait: wait.parse().unwrap(),
                    join,
                };
                let line = std::iter::once("agent".to_string()).chain(written.command_line());
                let read = Args::try_parse_from(line).unwrap().into_agent_args();
                assert_eq!(read, Ok(written));
            }
        }
    }
}
