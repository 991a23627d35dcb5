//! `formation-host serve`: the daemon of a host that runs some robots' agents.
//!
//! It waits on zenoh for bridges ([`bus_types::orchestrator_to_host::Open`]), over mutual TLS with the
//! pairing's certificates and zenoh's access control ([`crate::zconf`]); it refuses to start
//! without a pairing. For each simulation it takes, one
//! thread ([`Session`]) creates the agent-side services on this host's iceoryx2 under
//! `{sim}.{host}` with the schema attribute (so an agent of another schema is refused by name,
//! exactly as on the plant's host), starts the agents, relays their bytes, reaps them, and
//! removes the services when the run ends or the bridge goes away.
//!
//! What it runs is its own operator's choice: the programs declared with `--agent` and
//! `--agents` ([`crate::programs`]) and the built-in agent, asked for by name; how much one
//! peer may start is bounded (`--max-sims`, `--max-robots`, [`MAX_OPEN_BYTES`]). Within a
//! simulation every message must carry the run's tag ([`crate::secrets`]).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::host_to_orchestrator::Report;
use bus_types::orchestrator_to_host::{Control, Join, Open, MAX_CONTROL_BYTES, MAX_OPEN_BYTES};
use bus_types::outbox::{Outbox, SliceOutbox};
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::text::count;
use bus_types::{
    Bus, Capacity, Command, FrameHeader, RobotMeasurement, ServiceNames, Share, WaitMode,
    MAX_ROBOTS, SCHEMA_VERSION,
};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use scenario::Scenario;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait as _;

use crate::keys::Keys;
use crate::pairing::{Credentials, PairingFlags, Role};
use crate::programs::{Program, Programs};
use crate::remote_agents::{agent_command, AgentProcess, Scratch, GRACE};
use crate::secrets::{carries, Ignored};
use crate::wire;
use crate::zconf::{lockstep_publisher, zerr, Side, ZenohFlags};

/// Flags of `serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// This host's name, as the orchestrator's `--remote ID@NAME` names it (1 to 32 letters,
    /// digits, `-` or `_`).
    #[arg(long, value_name = "NAME", value_parser = crate::keys::check_host_name)]
    pub name: String,
    /// zenoh configuration.
    #[command(flatten)]
    pub zenoh: ZenohFlags,
    /// Directory holding the built-in `agent` binary [default: this program's own].
    #[arg(long, value_name = "DIR", env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Declares an agent program this host may run, as NAME=PROGRAM [ARGS] (one shell-quoted
    /// line, e.g. paper-py="python3 -m formation_agent.paper"); a robot asks for it with
    /// `agent = { program = "NAME" }`, a joiner with `add-follower --host HOST --program NAME`.
    /// The built-in agent is always offered as `builtin`. Repeatable.
    #[arg(long = "agent", value_name = "NAME=PROGRAM [ARGS]")]
    pub agents: Vec<String>,
    /// A TOML file of declared programs: `[programs.NAME]` tables with `command = [...]` and
    /// optional `env = { KEY = "VALUE" }`.
    #[arg(long = "agents", value_name = "FILE")]
    pub agents_file: Option<PathBuf>,
    /// Most simulations this host runs at once.
    #[arg(long, value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub max_sims: u32,
    /// Most robots one simulation may run here (its scenario robots and joiners), 1 to 10,000.
    #[arg(long, value_name = "N", default_value_t = bus_types::services::DEFAULT_ROBOTS, value_parser = clap::value_parser!(u32).range(1..=MAX_ROBOTS as i64))]
    pub max_robots: u32,
    /// Where the pairing's credentials are.
    #[command(flatten)]
    pub pairing: PairingFlags,
    /// For tests: claim this bus schema in the handshake instead of this build's.
    #[arg(long, value_name = "N", hide = true)]
    pub claim_schema: Option<u32>,
}

/// How often the daemon and its sessions run their idle checks (reaping, liveness, signals).
const IDLE_CHECK: Duration = Duration::from_millis(20);
/// How long a relay loop polls with yields after its last message before it naps.
pub const SPIN: Duration = Duration::from_millis(1);
/// The nap of an idle relay loop.
pub const NAP: Duration = Duration::from_micros(50);
/// How long a session waits to see its bridge's liveliness token before it gives up on it.
const BRIDGE_SEEN_WITHIN: Duration = Duration::from_secs(10);

/// Runs the daemon until SIGINT or SIGTERM.
pub fn run(args: &ServeArgs) -> anyhow::Result<()> {
    let host = args.name.clone();
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .context("cannot find this program's own path")?
            .parent()
            .expect("an executable lives in a directory")
            .to_path_buf(),
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("cannot install the SIGINT/SIGTERM handler")?;
    }
    let programs = Programs::new(&host, &bin_dir, &args.agents, args.agents_file.as_deref())?;
    let creds = Credentials::load(&args.pairing.dir()?, &host, Role::Host)?;
    let config = args.zenoh.config(Side::Daemon, &host, &creds)?;
    let limits = Limits {
        sims: args.max_sims as usize,
        robots: args.max_robots as usize,
    };
    // Whatever an earlier daemon killed with SIGKILL left on this host's bus goes now.
    sweep_dead_nodes();
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow!("cannot open the zenoh session: {e}"))?;
    let opens = session
        .declare_subscriber(Keys::open(&host))
        .wait()
        .map_err(|e| anyhow!("cannot subscribe on zenoh: {e}"))?;
    let _token = session
        .liveliness()
        .declare_token(Keys::daemon_token(&host))
        .wait()
        .map_err(|e| anyhow!("cannot declare the liveliness token: {e}"))?;
    let schema = args.claim_schema.unwrap_or(SCHEMA_VERSION);
    eprintln!(
        "formation-host: host {host} is serving (bus schema v{schema}, zenoh {}, TLS with the pairing in {}); programs: {}; Ctrl-C to stop",
        args.zenoh.zenoh_config.as_ref().map_or_else(
            || format!(
                "listening on {}",
                args.zenoh
                    .listen
                    .as_deref()
                    .unwrap_or(crate::zconf::DEFAULT_ENDPOINT)
            ),
            |f| format!("configured by {}", f.display())
        ),
        creds.ca.parent().map_or(String::new(), |d| d.display().to_string()),
        programs.describe()
    );
    let programs = Arc::new(programs);
    let mut ignored = Ignored::default();
    let mut running: HashMap<String, (u64, Arc<AtomicBool>, JoinHandle<()>)> = HashMap::new();
    while !stop.load(Ordering::Relaxed) {
        running.retain(|_, (_, _, t)| !t.is_finished());
        let Ok(Some(sample)) = opens.recv_timeout(IDLE_CHECK) else {
            continue;
        };
        // Bounded before it is parsed.
        if sample.payload().len() > MAX_OPEN_BYTES {
            eprintln!(
                "formation-host: ignored a request of {} bytes, more than the {MAX_OPEN_BYTES} a request may have",
                sample.payload().len()
            );
            ignored.count("formation-host", "request");
            continue;
        }
        let open: Open = match serde_json::from_slice::<Open>(&sample.payload().to_bytes()) {
            Ok(o) if o.secrets.well_formed() => o,
            Ok(_) => {
                ignored.count("formation-host", "request without well-formed run tags");
                continue;
            }
            Err(e) => {
                eprintln!("formation-host: ignored a request that is not one: {e}");
                continue;
            }
        };
        if bus_types::names::check_sim_name(&open.sim).is_err() {
            eprintln!(
                "formation-host: ignored a request for simulation `{}`: not a simulation name",
                open.sim
            );
            continue;
        }
        let keys = Keys::new(&host, &open.sim);
        let refuse = |reason: String| {
            eprintln!(
                "formation-host: refused simulation `{}`: {reason}",
                open.sim
            );
            put_report(
                &session,
                &keys,
                &open.secrets.host,
                &Report::Refused { reason },
            );
        };
        match running.get(&open.sim) {
            Some((nonce, _, _)) if *nonce == open.nonce => continue,
            Some(_) => {
                refuse(format!(
                    "host {host} runs a simulation named `{}` already",
                    open.sim
                ));
                continue;
            }
            None => {}
        }
        if running.len() >= limits.sims {
            refuse(format!(
                "host {host} runs {} already, the most it takes at once (serve --max-sims)",
                count(running.len(), "simulation")
            ));
            continue;
        }
        if open.max_robots == 0 || open.max_robots as usize > MAX_ROBOTS {
            refuse(format!(
                "simulation `{}` asks host {host} for a bus of {} robot ids; a bus holds 1 to {MAX_ROBOTS}",
                open.sim, open.max_robots
            ));
            continue;
        }
        if open.robots.len() > limits.robots {
            refuse(format!(
                "simulation `{}` asks host {host} to run {}, more than its limit of {} (serve --max-robots)",
                open.sim,
                count(open.robots.len(), "robot"),
                limits.robots
            ));
            continue;
        }
        if open.schema != schema
            || (open.schema == SCHEMA_VERSION && open.fingerprint != wire::fingerprint())
        {
            refuse(format!(
                "host {host} speaks bus schema v{schema} (layout {:016x}), simulation `{}` speaks v{} (layout {:016x}): build formation-host and the agents of both hosts from the same sources",
                wire::fingerprint(),
                open.sim,
                open.schema,
                open.fingerprint
            ));
            continue;
        }
        let session_stop = Arc::new(AtomicBool::new(false));
        let (s, h, p, st) = (
            session.clone(),
            host.clone(),
            programs.clone(),
            session_stop.clone(),
        );
        let sim = open.sim.clone();
        let nonce = open.nonce;
        let thread = std::thread::Builder::new()
            .name(format!("sim {sim}"))
            .spawn(move || {
                let keys = Keys::new(&h, &open.sim);
                if let Err(e) = Session::run(&s, &h, &open, &p, limits, &st) {
                    let reason = format!("host {h}: {e:#}");
                    eprintln!("formation-host: simulation `{}`: {reason}", open.sim);
                    put_report(&s, &keys, &open.secrets.host, &Report::Refused { reason });
                }
            })
            .context("cannot start a session thread")?;
        running.insert(sim, (nonce, session_stop, thread));
    }
    if let Some(s) = ignored.summary() {
        eprintln!("formation-host: host {host}: {s}");
    }
    eprintln!("formation-host: host {host} stopping");
    for (_, stop, _) in running.values() {
        stop.store(true, Ordering::Relaxed);
    }
    for (_, (_, _, t)) in running.drain() {
        let _ = t.join();
    }
    Ok(())
}

/// How much one simulation may ask of this host.
#[derive(Debug, Clone, Copy)]
struct Limits {
    /// Simulations at once.
    sims: usize,
    /// Robots per simulation.
    robots: usize,
}

/// Publishes `report` for the bridge of `keys`, tagged `tag`.
fn put_report(session: &zenoh::Session, keys: &Keys, tag: &str, report: &Report) {
    let text = serde_json::to_string(report).expect("a report serializes");
    if let Err(e) = session
        .put(keys.report(), text)
        .attachment(tag)
        .congestion_control(CongestionControl::Block)
        .wait()
    {
        eprintln!("formation-host: cannot send a report: {e}");
    }
}

/// Removes what dead processes left on this host's bus (creating a node does that).
fn sweep_dead_nodes() {
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    if let Ok(node) = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
    {
        let _ = node.try_cleanup_dead_nodes();
    }
}

/// A robot's share services on this host, and this daemon's port on them.
enum SharePort {
    /// A robot of this host: its agent publishes, the daemon subscribes (to send it up).
    Ours {
        _service: (PubSub<Share>, Event),
        rx: Subscriber<ipc::Service, Share, ()>,
    },
    /// A robot elsewhere: the daemon publishes what comes down.
    Theirs {
        _service: PubSub<Share>,
        tx: Box<Outbox<Share>>,
    },
}

/// One simulation's part on this host.
///
/// Its fields drop in order: the bus node, the share services and the agents' handles first,
/// then the plant-facing services ([`LocalSide`]), then the scratch directory.
struct Session<'a> {
    host: &'a str,
    keys: Keys,
    z: &'a zenoh::Session,
    bus: Bus,
    scenario: Scenario,
    scenario_file: PathBuf,
    programs: &'a Programs,
    limits: Limits,
    /// The run's tag on what this side sends.
    tag: String,
    shares: BTreeMap<u32, SharePort>,
    /// The robots whose agents run here.
    ours: BTreeSet<u32>,
    agents: Vec<AgentProcess>,
    /// Robots of this host that a robot elsewhere follows (from the newest frame).
    needed_up: BTreeSet<u32>,
    /// The measurement and command services and the daemon's ports on them.
    local: LocalSide,
    /// The directory of the scenario file the agents read.
    _scratch: Scratch,
}

/// What an [`Open`] asks of this host, checked before anything is created: the simulation's
/// service names on this host, its scenario, and each of its robots here with its program,
/// every one a program this host offers.
struct Request {
    local: ServiceNames,
    scenario: Scenario,
    wanted: Vec<(u32, Program)>,
}

impl Request {
    /// Checks `open`: a simulation name this host can take, a scenario that parses, and robots
    /// of that scenario each asking for a program this host offers ([`Programs::for_robot`]).
    fn check(host: &str, open: &Open, programs: &Programs) -> anyhow::Result<Self> {
        let local = ServiceNames::new(&open.sim)
            .on_host(host)
            .map_err(|e| anyhow!("simulation `{}` on host {host}: {e}", open.sim))?;
        let scenario = Scenario::from_toml(
            &open.scenario,
            &format!("the scenario of simulation `{}`", open.sim),
        )?;
        // Every robot's program is one this host offers, before anything is created.
        let mut wanted = Vec::new();
        for id in &open.robots {
            if scenario.robot(*id).is_none() {
                anyhow::bail!(
                    "robot {id} is not in the scenario of simulation `{}`",
                    open.sim
                );
            }
            wanted.push((
                *id,
                programs.for_robot(&scenario, *id).map_err(|e| anyhow!(e))?,
            ));
        }
        Ok(Self {
            local,
            scenario,
            wanted,
        })
    }
}

/// The plant-facing services of a simulation on this host's iceoryx2, created by the daemon
/// (the plant's role here): the measurements, which it publishes to this host's agents, and
/// the commands, to which it subscribes. Its ports drop before the services.
struct LocalSide {
    /// The frames from the plant's host, to this host's agents.
    frames_out: SliceOutbox<RobotMeasurement, FrameHeader>,
    /// The commands of this host's agents.
    command_rx: Subscriber<ipc::Service, [Command], ()>,
    /// The measurement and command services with their events.
    _services: (FrameService, Event, CommandService, Event),
    /// What the services hold: the run's robot ids, this host's agents.
    capacity: Capacity,
}

impl LocalSide {
    /// Creates the measurement and command services on `bus`, sized for `capacity`, with the
    /// daemon's ports on them.
    fn create(bus: &Bus, capacity: Capacity) -> anyhow::Result<Self> {
        let local = &bus.names;
        let create = Access::Create(capacity);
        let measurements = bus.measurements(create)?;
        let measurements_event = bus.measurements_event(create)?;
        let commands = bus.commands(create)?;
        let commands_event = bus.commands_event(create)?;
        let frame_tx = measurements
            .publisher_builder()
            .initial_max_slice_len(capacity.robots as usize)
            .create()
            .map_err(port_error)
            .context("cannot create the measurement publisher")?;
        let frames_out = SliceOutbox::new(
            frame_tx,
            &measurements_event,
            WaitMode::Block,
            &local.measurements(),
        )?;
        let command_rx = commands
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the command subscriber")?;
        Ok(Self {
            frames_out,
            command_rx,
            _services: (measurements, measurements_event, commands, commands_event),
            capacity,
        })
    }
}

/// A zenoh subscriber of a session, read by polling.
type Inbox = zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// A session's side of the zenoh link to its bridge: what comes down (frames, shares of robots
/// elsewhere, control messages, the bridges' liveliness tokens) and what goes up (commands and
/// shares of this host's robots), with the run's tags. Declared before the agents start, so
/// that nothing of theirs is missed; dropped after the session's last report.
struct Links {
    shares_up: zenoh::pubsub::Publisher<'static>,
    commands_up: zenoh::pubsub::Publisher<'static>,
    /// The tag of every lockstep message, built once: cloning it per message shares its bytes.
    tag_bytes: zenoh::bytes::ZBytes,
    /// The tag every message from the bridge must carry.
    from_bridge: String,
    /// Every bridge token of the simulation.
    bridge: Inbox,
    /// The key of the run's own bridge token: only it counts.
    bridge_key: String,
    control_in: Inbox,
    shares_in: Inbox,
    frames_in: Inbox,
}

impl Links {
    /// Subscribes to what the bridge of `open` sends to `keys` and declares what goes up.
    fn declare(z: &zenoh::Session, keys: &Keys, open: &Open) -> anyhow::Result<Self> {
        let frames_in = z.declare_subscriber(keys.frames()).wait().map_err(zerr)?;
        let shares_in = z
            .declare_subscriber(keys.shares_down())
            .wait()
            .map_err(zerr)?;
        let control_in = z.declare_subscriber(keys.control()).wait().map_err(zerr)?;
        // Every bridge token of the simulation is seen, only the run's own counts.
        let bridge_key = keys.bridge_token(&open.secrets.liveliness);
        let bridge = z
            .liveliness()
            .declare_subscriber(keys.bridge_tokens())
            .history(true)
            .wait()
            .map_err(zerr)?;
        let from_bridge = open.secrets.bridge.clone();
        let tag_bytes = zenoh::bytes::ZBytes::from(open.secrets.host.clone());
        let commands_up = lockstep_publisher(z, keys.commands())?;
        let shares_up = lockstep_publisher(z, keys.shares_up())?;
        Ok(Self {
            shares_up,
            commands_up,
            tag_bytes,
            from_bridge,
            bridge,
            bridge_key,
            control_in,
            shares_in,
            frames_in,
        })
    }
}

/// The state of a session's relay loop from one turn to the next.
struct Relay {
    /// The simulation's name, as the bridge gave it.
    sim: String,
    /// Who reports ignored messages.
    who: String,
    ignored: Ignored,
    /// When the relay began (the bridge's token must be seen within [`BRIDGE_SEEN_WITHIN`]).
    started: Instant,
    bridge_seen: bool,
    bridge_lost: bool,
    /// Since when the agents are being stopped, if they are.
    stopping: Option<Instant>,
    /// The last idle check.
    last_check: Instant,
    /// Whether a bad frame was reported already.
    warned_frame: bool,
    /// Whether a bad share was reported already.
    warned_share: bool,
}

impl<'a> Session<'a> {
    /// Runs simulation `open` on this host until it ends, its bridge goes away or the daemon
    /// stops (`stop`): checks the request, sets up the services and the zenoh links, starts the
    /// agents, relays, and tears down. On an error what was made goes as the session drops
    /// (agents still running are killed, services and scratch directory removed); the caller
    /// reports the error.
    fn run(
        z: &'a zenoh::Session,
        host: &'a str,
        open: &Open,
        programs: &'a Programs,
        limits: Limits,
        stop: &AtomicBool,
    ) -> anyhow::Result<()> {
        let request = Request::check(host, open, programs)?;
        let local_sim = request.local.sim().to_string();
        let (mut me, wanted) = Session::set_up(z, host, open, programs, limits, request)?;
        let links = Links::declare(z, &me.keys, open)?;
        me.start_agents(wanted)?;
        eprintln!(
            "formation-host: simulation `{}`: robots {:?} running on host {host} as `{local_sim}`",
            open.sim, open.robots,
        );
        me.report(&Report::Ready { local_sim });
        let bridge_lost = me.relay(&links, &open.sim, stop)?;
        me.tear_down(&open.sim, bridge_lost);
        Ok(())
    }

    /// Creates what simulation `open` needs on this host's iceoryx2, named by `request`: the
    /// bus node, the plant-facing services ([`LocalSide`]), a scratch directory with the
    /// scenario file, and the share services of every robot of the scenario. Returns the
    /// session with the robots to start here and their programs.
    fn set_up(
        z: &'a zenoh::Session,
        host: &'a str,
        open: &Open,
        programs: &'a Programs,
        limits: Limits,
        request: Request,
    ) -> anyhow::Result<(Self, Vec<(u32, Program)>)> {
        let Request {
            local,
            scenario,
            wanted,
        } = request;
        let bus = Bus::new(local.clone(), &local.host_node())?;
        // Every robot id of the run's bus; as many agents as this host runs for one simulation.
        let capacity = Capacity {
            robots: open.max_robots,
            agents: (limits.robots as u32).clamp(1, open.max_robots),
        };
        let local_side = LocalSide::create(&bus, capacity)?;
        let scratch = Scratch::create(local.sim())?;
        let scenario_file = scratch.0.join("scenario.toml");
        std::fs::write(&scenario_file, &open.scenario)
            .with_context(|| format!("cannot write {}", scenario_file.display()))?;
        let mut me = Session {
            host,
            keys: Keys::new(host, &open.sim),
            z,
            bus,
            scenario,
            scenario_file,
            programs,
            limits,
            tag: open.secrets.host.clone(),
            shares: BTreeMap::new(),
            ours: open.robots.iter().copied().collect(),
            agents: Vec::new(),
            needed_up: BTreeSet::new(),
            local: local_side,
            _scratch: scratch,
        };
        let ids: Vec<u32> = me.scenario.robots.iter().map(|r| r.id).collect();
        for id in ids {
            me.ensure_share(id)?;
        }
        Ok((me, wanted))
    }

    /// Starts the agent of each robot of `wanted` with its program and reports each.
    fn start_agents(&mut self, wanted: Vec<(u32, Program)>) -> anyhow::Result<()> {
        for (id, program) in wanted {
            let pid = self.start(id, &program, None)?;
            self.report(&Report::Started { robot: id, pid });
        }
        Ok(())
    }

    /// Relays between the bridge (`links`) and this host's agents until the agents are gone
    /// after the run's end, the bridge's loss or `stop`; returns whether the bridge was lost.
    /// Every message from the bridge must carry its tag; what is not well formed is dropped.
    fn relay(&mut self, links: &Links, sim: &str, stop: &AtomicBool) -> anyhow::Result<bool> {
        let mut relay = Relay {
            sim: sim.to_string(),
            who: format!("formation-host: simulation `{sim}`"),
            ignored: Ignored::default(),
            started: Instant::now(),
            bridge_seen: false,
            bridge_lost: false,
            stopping: None,
            last_check: Instant::now(),
            warned_frame: false,
            warned_share: false,
        };
        let mut last_busy = Instant::now();
        loop {
            let mut busy = self.frames_down(links, &mut relay)?;
            busy |= self.shares_down(links, &mut relay)?;
            busy |= self.control(links, &mut relay);
            busy |= self.commands_up(links)?;
            busy |= self.shares_up(links)?;
            if relay.last_check.elapsed() >= IDLE_CHECK {
                relay.last_check = Instant::now();
                if self.idle_check(links, &mut relay, stop) {
                    break;
                }
            }
            if busy {
                last_busy = Instant::now();
            } else if last_busy.elapsed() < SPIN {
                std::thread::yield_now();
            } else {
                std::thread::sleep(NAP);
            }
        }
        if let Some(s) = relay.ignored.summary() {
            eprintln!("{}: {s}", relay.who);
        }
        Ok(relay.bridge_lost)
    }

    /// Hands the bridge's frames to this host's agents: only tagged, well-formed ones
    /// ([`valid_frame`]), after [`Session::on_frame`]. A stop frame starts the agents' end.
    /// Returns whether there was any.
    fn frames_down(&mut self, links: &Links, relay: &mut Relay) -> anyhow::Result<bool> {
        let mut busy = false;
        while let Ok(Some(s)) = links.frames_in.try_recv() {
            busy = true;
            if !carries(&s, &links.from_bridge) {
                relay.ignored.count(&relay.who, "frame");
                continue;
            }
            let held = self.local.capacity.robots;
            let Some((frame, entries)) = wire::read_frame(&s.payload().to_bytes(), held as usize)
                .filter(|(f, e)| valid_frame(f, e, held))
            else {
                if !std::mem::replace(&mut relay.warned_frame, true) {
                    eprintln!("formation-host: simulation `{}`: dropped a frame that is not one (wrong length or values)", relay.sim);
                }
                continue;
            };
            self.on_frame(&entries)?;
            self.local.frames_out.send(frame, &entries)?;
            if frame.flags & FRAME_STOP != 0 && relay.stopping.is_none() {
                relay.stopping = Some(Instant::now());
            }
        }
        Ok(busy)
    }

    /// Hands the bridge's shares of robots elsewhere to this host's followers: only tagged ones
    /// of robots on the bus and not of this host. Returns whether there was any.
    fn shares_down(&mut self, links: &Links, relay: &mut Relay) -> anyhow::Result<bool> {
        let mut busy = false;
        while let Ok(Some(s)) = links.shares_in.try_recv() {
            busy = true;
            if !carries(&s, &links.from_bridge) {
                relay.ignored.count(&relay.who, "share");
                continue;
            }
            match wire::read::<Share>(&s.payload().to_bytes()) {
                Some(share)
                    if (share.robot as usize) < MAX_ROBOTS && !self.ours.contains(&share.robot) =>
                {
                    self.ensure_share(share.robot)?;
                    if let Some(SharePort::Theirs { tx, .. }) = self.shares.get(&share.robot) {
                        tx.send(share)?;
                    }
                }
                _ => {
                    if !std::mem::replace(&mut relay.warned_share, true) {
                        eprintln!("formation-host: simulation `{}`: dropped a share that is not one of a robot elsewhere", relay.sim);
                    }
                }
            }
        }
        Ok(busy)
    }

    /// Obeys the bridge's control messages (only tagged ones of at most [`MAX_CONTROL_BYTES`]):
    /// a join, a signal to one of this session's agents (by robot and pid), the run's end.
    /// Returns whether there was any.
    fn control(&mut self, links: &Links, relay: &mut Relay) -> bool {
        let mut busy = false;
        while let Ok(Some(s)) = links.control_in.try_recv() {
            busy = true;
            if !carries(&s, &links.from_bridge) || s.payload().len() > MAX_CONTROL_BYTES {
                relay.ignored.count(&relay.who, "control message");
                continue;
            }
            match serde_json::from_slice::<Control>(&s.payload().to_bytes()) {
                Ok(Control::Join(j)) => self.join(&j),
                Ok(Control::Signal { robot, pid, signal }) => {
                    if let Some(a) = self
                        .agents
                        .iter_mut()
                        .find(|a| a.robot == robot && a.pid() == pid)
                    {
                        a.signal(signal);
                    }
                }
                Ok(Control::End) => {
                    relay.stopping.get_or_insert_with(Instant::now);
                    self.agents.iter_mut().for_each(AgentProcess::terminate);
                }
                Err(e) => eprintln!("formation-host: ignored a control message: {e}"),
            }
        }
        busy
    }

    /// Sends this host's robots' commands up to the bridge, tagged. Returns whether there was
    /// any.
    fn commands_up(&self, links: &Links) -> anyhow::Result<bool> {
        let mut busy = false;
        while let Some(s) = self.local.command_rx.receive().map_err(port_error)? {
            busy = true;
            // Only this host's robots speak through this host; pid and schema go unchanged.
            for c in s.payload().iter().filter(|c| self.ours.contains(&c.robot)) {
                links
                    .commands_up
                    .put(wire::bytes_of::<Command>(c).to_vec())
                    .attachment(links.tag_bytes.clone())
                    .wait()
                    .map_err(zerr)?;
            }
        }
        Ok(busy)
    }

    /// Sends up the shares of this host's robots that robots elsewhere follow, tagged. Returns
    /// whether there was any.
    fn shares_up(&self, links: &Links) -> anyhow::Result<bool> {
        let mut busy = false;
        for (id, port) in &self.shares {
            if let SharePort::Ours { rx, .. } = port {
                while let Some(s) = rx.receive().map_err(port_error)? {
                    busy = true;
                    if s.robot == *id && self.needed_up.contains(id) {
                        links
                            .shares_up
                            .put(wire::bytes_of::<Share>(&s).to_vec())
                            .attachment(links.tag_bytes.clone())
                            .wait()
                            .map_err(zerr)?;
                    }
                }
            }
        }
        Ok(busy)
    }

    /// The relay's idle check: follows the run's bridge token (lost when it goes, or is not
    /// seen within [`BRIDGE_SEEN_WITHIN`]), stops the agents when the bridge is lost or the
    /// daemon stops, reaps them, and kills those that outlive the grace. Returns whether the
    /// session is over: it is stopping and no agent is left.
    fn idle_check(&mut self, links: &Links, relay: &mut Relay, stop: &AtomicBool) -> bool {
        while let Ok(Some(s)) = links.bridge.try_recv() {
            if s.key_expr().as_str() != links.bridge_key {
                relay.ignored.count(&relay.who, "bridge liveliness token");
                continue;
            }
            match s.kind() {
                SampleKind::Put => relay.bridge_seen = true,
                SampleKind::Delete => relay.bridge_lost = true,
            }
        }
        if !relay.bridge_seen && relay.started.elapsed() > BRIDGE_SEEN_WITHIN {
            relay.bridge_lost = true;
        }
        if relay.bridge_lost || stop.load(Ordering::Relaxed) {
            if relay.bridge_lost {
                eprintln!(
                    "formation-host: simulation `{}`: its bridge is gone; stopping robots {:?}",
                    relay.sim,
                    self.agents.iter().map(|a| a.robot).collect::<Vec<_>>()
                );
            }
            self.agents.iter_mut().for_each(AgentProcess::terminate);
            relay.stopping.get_or_insert_with(Instant::now);
        }
        self.reap();
        if let Some(since) = relay.stopping {
            if since.elapsed() > GRACE {
                self.agents.iter_mut().for_each(AgentProcess::terminate);
            }
            if since.elapsed() > GRACE * 2 {
                for a in &mut self.agents {
                    eprintln!(
                        "formation-host: robot {}'s agent (pid {}) did not stop; killed it",
                        a.robot,
                        a.pid()
                    );
                    a.kill();
                }
                self.reap();
            }
            if self.agents.is_empty() {
                return true;
            }
        }
        false
    }

    /// Ends the session: its ports and services go before the last report, so that "done"
    /// means nothing is left here; no report goes to a bridge that is lost.
    fn tear_down(self, sim: &str, bridge_lost: bool) {
        let (keys, z, tag, host) = (self.keys.clone(), self.z, self.tag.clone(), self.host);
        drop(self);
        eprintln!("formation-host: simulation `{sim}` ended on host {host}");
        if !bridge_lost {
            put_report(z, &keys, &tag, &Report::Done);
        }
    }

    fn report(&self, r: &Report) {
        put_report(self.z, &self.keys, &self.tag, r);
    }

    /// Starts robot `id`'s agent (its share service first); returns its pid.
    fn start(&mut self, id: u32, program: &Program, join: Option<&Join>) -> anyhow::Result<u32> {
        if !self.ours.contains(&id) && self.ours.len() >= self.limits.robots {
            anyhow::bail!(
                "host {} runs {} of this simulation already, its limit (serve --max-robots)",
                self.host,
                count(self.ours.len(), "robot")
            );
        }
        self.ours.insert(id);
        // A port of this robot made while it was another host's goes: it is ours now.
        if matches!(self.shares.get(&id), Some(SharePort::Theirs { .. })) {
            self.shares.remove(&id);
        }
        self.ensure_share(id)?;
        let cmd = agent_command(program, self.bus.names.sim(), &self.scenario_file, id, join);
        let agent = AgentProcess::spawn(id, cmd)?;
        let pid = agent.pid();
        self.agents.push(agent);
        Ok(pid)
    }

    /// A follower joining on this host.
    fn join(&mut self, j: &Join) {
        if j.robot as usize >= MAX_ROBOTS || j.leader as usize >= MAX_ROBOTS {
            return self.report(&Report::Failed {
                robot: j.robot,
                reason: format!(
                    "robot {} or leader {} is past the bus limit",
                    j.robot, j.leader
                ),
            });
        }
        if self.agents.iter().any(|a| a.robot == j.robot) {
            return self.report(&Report::Failed {
                robot: j.robot,
                reason: format!("robot {}'s agent still runs on host {}", j.robot, self.host),
            });
        }
        let program = match self.programs.get(j.program.as_deref()) {
            Ok(p) => p,
            Err(reason) => {
                eprintln!(
                    "formation-host: refused robot {} of simulation `{}`: {reason}",
                    j.robot,
                    self.keys_sim()
                );
                return self.report(&Report::Failed {
                    robot: j.robot,
                    reason,
                });
            }
        };
        let result = self
            .ensure_share(j.leader)
            .and_then(|()| self.start(j.robot, &program, Some(j)));
        match result {
            Ok(pid) => {
                eprintln!(
                    "formation-host: starting robot {} (pid {pid}) to follow robot {}",
                    j.robot, j.leader
                );
                self.report(&Report::Started {
                    robot: j.robot,
                    pid,
                });
            }
            Err(e) => self.report(&Report::Failed {
                robot: j.robot,
                reason: format!("host {}: {e:#}", self.host),
            }),
        }
    }

    /// The simulation's name on the plant's host.
    fn keys_sim(&self) -> &str {
        self.bus.names.sim()
    }

    /// Creates robot `id`'s share services on this host, if they do not exist yet, with the
    /// daemon's port: a subscriber for a robot of this host, an outbox for one elsewhere.
    fn ensure_share(&mut self, id: u32) -> anyhow::Result<()> {
        if self.shares.contains_key(&id) {
            return Ok(());
        }
        let create = Access::Create(self.local.capacity);
        let service = self.bus.share(id, create)?;
        let event = self.bus.share_event(id, create)?;
        let port = if self.ours.contains(&id) {
            let rx = service
                .subscriber_builder()
                .create()
                .map_err(port_error)
                .with_context(|| format!("cannot subscribe to robot {id}'s share"))?;
            SharePort::Ours {
                _service: (service, event),
                rx,
            }
        } else {
            let tx = service
                .publisher_builder()
                .create()
                .map_err(port_error)
                .with_context(|| format!("cannot publish robot {id}'s share"))?;
            let tx = Box::new(Outbox::new(
                tx,
                &event,
                WaitMode::Block,
                &self.bus.names.share(id),
            )?);
            SharePort::Theirs {
                _service: service,
                tx,
            }
        };
        self.shares.insert(id, port);
        Ok(())
    }

    /// Before a frame of `entries` goes to this host's agents: every robot in it has its share
    /// service here, and the shares of this host's robots that robots elsewhere follow are
    /// known.
    fn on_frame(&mut self, entries: &[RobotMeasurement]) -> anyhow::Result<()> {
        self.needed_up.clear();
        for (i, slot) in entries.iter().enumerate() {
            if slot.active == 0 {
                continue;
            }
            self.ensure_share(i as u32)?;
            if self.ours.contains(&(i as u32)) {
                continue;
            }
            for l in [slot.leader, slot.next_leader] {
                if l != NO_ROBOT && self.ours.contains(&l) {
                    self.needed_up.insert(l);
                }
            }
        }
        Ok(())
    }

    /// Reaps exited agents and reports each.
    fn reap(&mut self) {
        let mut i = 0;
        while i < self.agents.len() {
            match self.agents[i].poll() {
                Some(st) => {
                    use std::os::unix::process::ExitStatusExt as _;
                    let a = self.agents.remove(i);
                    // Agents leave the cleanup of dead nodes to this process on its host
                    // (`Bus::for_one_of_many`): one that did not end cleanly left its ports on
                    // the run's services, counted against their limits.
                    if st.code().is_none() {
                        let _ = self.bus.node.try_cleanup_dead_nodes();
                    }
                    self.report(&Report::Exited {
                        robot: a.robot,
                        pid: a.pid(),
                        status: st.into_raw(),
                    });
                }
                None => i += 1,
            }
        }
    }
}

/// Whether a frame from the plant's host is one: known flags, at most `held` robots (the run's
/// bus), each entry active or not and naming robots the bus has.
fn valid_frame(f: &FrameHeader, entries: &[RobotMeasurement], held: u32) -> bool {
    let robot = |id: u32| id == NO_ROBOT || id < held;
    f.flags & !FRAME_STOP == 0
        && f.active_robots <= held
        && entries.len() <= held as usize
        && entries.iter().all(|s| {
            s.active <= 1
                && s.has_leader <= 1
                && (s.active == 0 || (robot(s.leader) && robot(s.next_leader)))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_with_unknown_flags_or_robots_past_the_bus_are_refused() {
        let held = 8;
        let mut f = FrameHeader::default();
        let mut e = vec![RobotMeasurement::default(); held as usize];
        assert!(valid_frame(&f, &e, held));
        e[3].active = 1;
        e[3].leader = NO_ROBOT;
        e[3].next_leader = 2;
        assert!(valid_frame(&f, &e, held));
        e[3].next_leader = held;
        assert!(!valid_frame(&f, &e, held));
        e[3].next_leader = 2;
        f.flags = 2;
        assert!(!valid_frame(&f, &e, held));
        f.flags = FRAME_STOP;
        e[5].active = 7;
        assert!(!valid_frame(&f, &e, held));
        e[5].active = 0;
        assert!(valid_frame(&f, &e, held));
        f.active_robots = held + 1;
        assert!(!valid_frame(&f, &e, held));
    }
}
