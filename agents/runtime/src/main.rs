//! The agent process: one robot's controller.
//!
//! Normally started by `orchestrator spawn`; to start one by hand (say, under a debugger), run an
//! orchestrator with `--external ID` and use the command line it prints.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context as _;
use bus_types::codes::AgentExit;
use bus_types::{ServiceNames, WaitMode};
use clap::Parser;
use lockstep::Agent;
use scenario::Scenario;

/// One robot's controller in the formation co-simulation: each tick it reads its measurements,
/// shares its own v, w, theta with its followers, reads its leader's, and answers the plant with
/// its motor voltages.
///
/// Exit codes: 0 the run ended normally, 1 failed, 2 bad scenario or robot id, 3 refused:
/// another process answers for this robot in the running simulation.
#[derive(Debug, Parser)]
#[command(name = "agent", version)]
struct Args {
    /// Simulation name: the bus namespace shared with the orchestrator and the plant.
    #[arg(long, default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    sim: String,
    /// The resolved scenario (OUT/scenario.toml of the orchestrator) or a built-in name.
    #[arg(long, value_name = "NAME|FILE")]
    scenario: String,
    /// This agent's robot id in the scenario.
    #[arg(long, value_name = "ID")]
    robot: u32,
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

/// Milliseconds a joining agent waits before it opens its ports (tests only).
const JOIN_DELAY_ENV: &str = "FORMATION_JOIN_DELAY_MS";

fn main() -> ExitCode {
    let args = Args::parse();
    let scenario = match Scenario::load(&args.scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("robot {}: error: {e}", args.robot);
            return ExitCode::from(AgentExit::BadInput);
        }
    };
    let spec = match (scenario.robot(args.robot), args.leader) {
        (Some(_), Some(_)) => {
            eprintln!(
                "robot {}: error: robot {} is in the scenario; --leader is only for a robot that joins",
                args.robot, args.robot
            );
            return ExitCode::from(AgentExit::BadInput);
        }
        (Some(r), None) => Some(r.clone()),
        (None, Some(leader)) => Some(scenario::RobotSpec {
            id: args.robot,
            leader: Some(leader),
            separation: args.separation,
            bearing_deg: args.bearing_deg,
            // The controller does not use the pose; the plant holds the body.
            pose: scenario::PoseSpec {
                x: 0.0,
                y: 0.0,
                theta_deg: 0.0,
            },
            friction: None,
            controller: None,
        }),
        (None, None) => None,
    };
    let Some(spec) = spec else {
        let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.to_string()).collect();
        eprintln!(
            "robot {}: error: {} has no robot {} (robots: {}); a joining robot needs --leader, --separation and --bearing-deg",
            args.robot,
            args.scenario,
            args.robot,
            ids.join(", ")
        );
        return ExitCode::from(AgentExit::BadInput);
    };
    match run(&args, &scenario, &spec) {
        Ok(()) => ExitCode::from(AgentExit::Ok),
        Err(e) if e.downcast_ref::<agent_runtime::Refused>().is_some() => {
            eprintln!("robot {}: error: {e:#}", args.robot);
            ExitCode::from(AgentExit::Refused)
        }
        Err(e) => {
            eprintln!("robot {}: error: {e:#}", args.robot);
            ExitCode::from(AgentExit::Failed)
        }
    }
}

fn run(args: &Args, scenario: &Scenario, spec: &scenario::RobotSpec) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the SIGINT/SIGTERM handler")?;
    }
    // Fault injection for tests: a joiner that is slow to come up, so that it can be killed in
    // the middle of its handshake.
    if args.leader.is_some() {
        if let Some(ms) = std::env::var(JOIN_DELAY_ENV)
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            std::thread::sleep(std::time::Duration::from_millis(ms));
            // Told to stop meanwhile (a join the plant dropped): nothing to open.
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
        }
    }
    let agent = Agent::new(
        spec.id,
        scenario::build_controller(scenario, spec),
        scenario.link,
    );
    agent_runtime::run(
        &ServiceNames::new(&args.sim),
        agent,
        spec.leader,
        args.wait,
        &stop,
    )
}
