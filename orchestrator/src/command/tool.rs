//! `orchestrator add-follower` and `orchestrator remove`: requests to a running simulation's
//! orchestrator, which checks them, acts at a tick boundary and answers.

use std::time::{Duration, Instant};

use anyhow::anyhow;
use bus_types::codes::{OrchestratorExit, ReplyStatus, RequestKind};
use bus_types::services::{Access, MAX_TOOLS};
use bus_types::{Bus, BusError, ServiceNames};
use bus_types::{Reply, Request};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;

/// Flags of `add-follower`.
#[derive(Clone, Debug, clap::Args)]
pub struct AddFollowerArgs {
    /// Simulation name (the --sim of its orchestrator).
    #[arg(long, value_name = "NAME", default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    pub sim: String,
    /// Id of the robot to follow.
    #[arg(long, value_name = "ID")]
    pub leader: u32,
    /// Desired separation l_d to the leader, in m.
    #[arg(long, value_name = "L", default_value_t = 2.0)]
    pub separation: f64,
    /// Desired bearing psi_d in the leader's frame, in degrees (+120: behind on its left,
    /// -120: behind on its right, 180: straight behind).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 180.0,
        allow_hyphen_values = true
    )]
    pub bearing: f64,
    /// Initial axle-midpoint pose X,Y in m and THETA in degrees [default: 1 m behind its slot,
    /// at rest, with the leader's heading].
    #[arg(long, value_name = "X,Y,THETA", value_parser = parse_pose, allow_hyphen_values = true)]
    pub pose: Option<[f64; 3]>,
    /// The joiner's own agent process instead of the built-in `agent`, as one shell-quoted
    /// command line (e.g. "python3 -m formation_agent.paper"); it gets the same arguments as
    /// every agent. The program is looked up in this shell's PATH (an activated virtual
    /// environment counts) and started by the running orchestrator, with its environment.
    #[arg(long, value_name = "COMMAND LINE", conflicts_with = "host")]
    pub command: Option<String>,
    /// Run the joiner's agent on this other host of the simulation (one of its `spawn --remote
    /// ID@HOST` hosts), started there by its `formation-host serve` daemon: the built-in agent,
    /// or the one of the host's declared programs that --program names.
    #[arg(long, value_name = "HOST")]
    pub host: Option<String>,
    /// With --host: the name of one of the agent programs that host declares (`formation-host
    /// serve --agent NAME=PROGRAM`); no command line is ever sent to another host.
    #[arg(long, value_name = "NAME", requires = "host", value_parser = bus_types::orchestrator_to_host::check_program_name)]
    pub program: Option<String>,
    /// Run the joiner's controller in the running process of a group of the built-in agent
    /// (`spawn --robots-per-agent`, a scenario's `[[groups]]`) instead of a process of its own:
    /// the group of robot ROBOT, any of its robots.
    #[arg(long, value_name = "ROBOT", conflicts_with_all = ["command", "host"])]
    pub into_group: Option<u32>,
    /// Seconds to wait for the robot to be in.
    #[arg(long, value_name = "SECS", default_value = "20", value_parser = bus_types::time::parse_seconds)]
    pub timeout: Duration,
}

/// Flags of `remove`.
#[derive(Clone, Debug, clap::Args)]
pub struct RemoveArgs {
    /// Simulation name (the --sim of its orchestrator).
    #[arg(long, value_name = "NAME", default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    pub sim: String,
    /// Id of the robot to remove.
    #[arg(long, value_name = "ID")]
    pub robot: u32,
    /// If the robot leads others, make them follow its own leader with the same separation and
    /// bearing (without this, removing a leader is refused).
    #[arg(long)]
    pub reassign: bool,
    /// Seconds to wait for the robot to be out.
    #[arg(long, value_name = "SECS", default_value = "20", value_parser = bus_types::time::parse_seconds)]
    pub timeout: Duration,
}

fn parse_pose(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("`{s}` is not X,Y,THETA (three numbers: m, m, degrees)");
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut p = [0.0f64; 3];
    for (v, part) in p.iter_mut().zip(&parts) {
        *v = part.trim().parse().map_err(|_| bad())?;
        if !v.is_finite() {
            return Err(bad());
        }
    }
    Ok(p)
}

/// Runs `add-follower`; returns the exit code and the message.
pub fn add_follower(args: &AddFollowerArgs) -> anyhow::Result<(OrchestratorExit, String)> {
    // The numbers are checked by the running simulation's orchestrator, which knows its
    // scenario's sanity bounds, as it checks the scenario's own robots.
    if let Some(h) = &args.host {
        if let Err(e) = crate::run_config::check_host(h) {
            return Ok((OrchestratorExit::BadInput, format!("error: --host: {e}")));
        }
    }
    // On another host the request's command holds the declared program's name alone.
    let command = match &args.command {
        _ if args.program.is_some() => args.program.clone().map(|p| vec![p]),
        Some(line) => match agent_command(line) {
            Ok(argv) => Some(argv),
            Err(e) => return Ok((OrchestratorExit::BadInput, format!("error: --command: {e}"))),
        },
        None => None,
    };
    let req = Request {
        kind: RequestKind::AddFollower.as_u32(),
        leader: args.leader,
        separation_m: args.separation,
        bearing_deg: args.bearing,
        has_pose: args.pose.is_some() as u32,
        pose: args.pose.unwrap_or_default(),
        into_group: args.into_group.unwrap_or(bus_types::NO_ROBOT),
        ..Request::default()
    };
    let req = match &command {
        Some(argv) => match req.with_command(argv) {
            Some(r) => r,
            None => {
                return Ok((
                    OrchestratorExit::BadInput,
                    format!(
                        "error: --command: longer than {} bytes",
                        bus_types::REQUEST_COMMAND
                    ),
                ))
            }
        },
        None => req,
    };
    let req = match &args.host {
        Some(h) => req.with_host(h).expect("a checked host name fits"),
        None => req,
    };
    Ok(match ask(&args.sim, req, args.timeout)? {
        Some(reply) => outcome(&reply),
        None => interrupted(&args.sim),
    })
}

/// A shell-quoted command line as argv, its program resolved through this process's PATH (so
/// that the orchestrator, whose PATH may differ, starts the program the user means).
fn agent_command(line: &str) -> Result<Vec<String>, String> {
    let mut argv =
        shlex::split(line).ok_or_else(|| format!("`{line}` is not a valid command line"))?;
    let Some(program) = argv.first_mut() else {
        return Err("the command line is empty".into());
    };
    if !program.contains('/') {
        let found = crate::cosim::children::find_program(&std::process::Command::new(&*program))?;
        // Absolute, but not resolved: a virtual environment's `python3` is a symlink that must
        // stay one.
        *program = std::path::absolute(&found)
            .map_err(|e| format!("`{program}`: {e}"))?
            .display()
            .to_string();
    } else {
        let p = std::path::Path::new(program.as_str());
        if !p.is_file() {
            return Err(format!("`{program}` is not a file"));
        }
        *program = std::path::absolute(p)
            .map_err(|e| format!("`{program}`: {e}"))?
            .display()
            .to_string();
    }
    Ok(argv)
}

/// Runs `remove`; returns the exit code and the message.
pub fn remove(args: &RemoveArgs) -> anyhow::Result<(OrchestratorExit, String)> {
    let req = Request {
        kind: RequestKind::Remove.as_u32(),
        robot: args.robot,
        reassign: args.reassign as u32,
        ..Request::default()
    };
    Ok(match ask(&args.sim, req, args.timeout)? {
        Some(reply) => outcome(&reply),
        None => interrupted(&args.sim),
    })
}

/// Ctrl-C or SIGTERM while the answer was awaited.
fn interrupted(sim: &str) -> (OrchestratorExit, String) {
    (
        OrchestratorExit::Interrupted,
        format!(
            "interrupted while waiting for simulation `{sim}` to answer; the request was sent and may still be carried out"
        ),
    )
}

fn outcome(reply: &Reply) -> (OrchestratorExit, String) {
    match ReplyStatus::try_from(reply.status) {
        Ok(ReplyStatus::Done) => (OrchestratorExit::Ok, reply.text().to_string()),
        Ok(ReplyStatus::Refused) => (
            OrchestratorExit::BadInput,
            format!("error: {}", reply.text()),
        ),
        _ => (
            OrchestratorExit::RunFailed,
            format!("error: {}", reply.text()),
        ),
    }
}

/// Sends `req` to simulation `sim`'s orchestrator and waits for its answer; `None` when
/// Ctrl-C or SIGTERM ended the wait (looked at every few milliseconds).
fn ask(sim: &str, mut req: Request, timeout: Duration) -> anyhow::Result<Option<Reply>> {
    let interrupts = crate::interrupt::Interrupts::start();
    let names = ServiceNames::new(sim);
    let bus = Bus::new(names.clone(), &names.tool_node(std::process::id()))?;
    let full = || {
        anyhow!(
            "simulation `{sim}` is serving as many tools as it can at once ({MAX_TOOLS} `add-follower` or `remove`): try again when one has finished"
        )
    };
    let not_running = |e: BusError| {
        match e {
        BusError::DoesNotExist(_) => anyhow!(
            "no simulation named `{sim}` is running (start one with `orchestrator spawn --sim {sim}`)"
        ),
        BusError::Full { .. } => full(),
        e => e.into(),
    }
    };
    let requests = bus.requests(Access::Open).map_err(not_running)?;
    let replies = bus.replies(Access::Open).map_err(not_running)?;
    let rx = replies.subscriber_builder().create().map_err(|e| match e {
        SubscriberCreateError::ExceedsMaxSupportedSubscribers => full(),
        e => anyhow!("cannot subscribe to the replies: {e:?}"),
    })?;
    let tx = requests.publisher_builder().create().map_err(|e| match e {
        PublisherCreateError::ExceedsMaxSupportedPublishers => full(),
        e => anyhow!("cannot publish a request: {e:?}"),
    })?;
    req.nonce = nonce();
    let start = Instant::now();
    // A request no subscriber took (the simulation is creating its services) is sent again.
    while tx
        .send_copy(req)
        .map_err(|e| anyhow!("cannot send the request: {e:?}"))?
        == 0
    {
        if interrupts.count() > 0 {
            return Ok(None);
        }
        if start.elapsed() > timeout {
            anyhow::bail!(
                "simulation `{sim}` did not take requests within {} s",
                timeout.as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    loop {
        while let Ok(Some(s)) = rx.receive() {
            if s.payload().nonce == req.nonce {
                return Ok(Some(*s.payload()));
            }
        }
        if interrupts.count() > 0 {
            return Ok(None);
        }
        if start.elapsed() > timeout {
            anyhow::bail!(
                "simulation `{sim}` did not answer within {} s",
                timeout.as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A request id unique enough across processes: pid and the clock.
fn nonce() -> u64 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    ((std::process::id() as u64) << 40) ^ t
}
