//! `formation-host bridge`: the plant's host's end of the link to one other host, started by the
//! orchestrator for the robots it runs there.
//!
//! It finds the host's daemon (its zenoh liveliness token), asks it to run the robots (the
//! resolved scenario goes along), then relays: every measurement frame down, the host's commands
//! and the shares robots here follow up, and the shares the host's robots follow down. It talks
//! to the orchestrator in JSON lines: [`Control`] on its stdin, [`Report`] on its stdout.
//! It exits with a [`BridgeExit`] code: [`BridgeExit::HostLost`] when the daemon goes away.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead as _, Write as _};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use bus_types::codes::BridgeExit;
use bus_types::host_to_orchestrator::Report;
use bus_types::orchestrator_to_host::{Control, Open};
use bus_types::outbox::{Outbox, SliceOutbox};
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, PubSub};
use bus_types::time::parse_seconds;
use bus_types::{
    Bus, Command, FrameHeader, RobotMeasurement, ServiceNames, Share, WaitMode, MAX_ROBOTS,
    SCHEMA_VERSION,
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
use crate::remote_agents::GRACE;
use crate::secrets::{carries, Ignored};
use crate::serve::{NAP, SPIN};
use crate::wire;
use crate::zconf::{lockstep_publisher, zerr, Side, ZenohFlags};

/// Flags of `bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeArgs {
    /// The simulation name (the orchestrator's `--sim`).
    #[arg(long, value_name = "NAME", value_parser = bus_types::names::check_sim_name)]
    pub sim: String,
    /// The host whose daemon runs the robots (its `serve --name`).
    #[arg(long, value_name = "NAME", value_parser = crate::keys::check_host_name)]
    pub host: String,
    /// The robots whose agents run on that host, comma-separated.
    #[arg(long, value_name = "IDS", value_delimiter = ',', required = true)]
    pub robots: Vec<u32>,
    /// The resolved scenario (the run's scenario.toml).
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// How the plant's host's processes wait (block, spin, spin-nap:US): the bridge wakes the
    /// plant and the local followers in block mode.
    #[arg(long, value_name = "MODE")]
    pub wait: WaitMode,
    /// Seconds to wait for the host's daemon to answer.
    #[arg(long, value_name = "SECS", default_value = "30", value_parser = parse_seconds)]
    pub startup_timeout: Duration,
    /// Robot ids the simulation's bus holds (the orchestrator's `--max-robots`): the entries of
    /// every frame, which the host's bus must hold too.
    #[arg(long, value_name = "N", default_value_t = bus_types::services::DEFAULT_ROBOTS,
          value_parser = clap::value_parser!(u32).range(1..=MAX_ROBOTS as i64))]
    pub max_robots: u32,
    /// zenoh configuration.
    #[command(flatten)]
    pub zenoh: ZenohFlags,
    /// Where the pairing's credentials are.
    #[command(flatten)]
    pub pairing: PairingFlags,
}

/// How often the bridge repeats its request until the daemon answers.
const ASK_EVERY: Duration = Duration::from_millis(500);
/// How often the bridge runs its idle checks (liveness, signals).
const IDLE_CHECK: Duration = Duration::from_millis(20);

/// Why the bridge stops.
struct Exit(BridgeExit, String);

/// Runs the bridge; returns its exit code, having said why on stderr.
pub fn run(args: &BridgeArgs) -> BridgeExit {
    match Bridge::run(args) {
        Ok(Exit(code, message)) => {
            if !message.is_empty() {
                eprintln!("formation-host bridge: {message}");
                if code != BridgeExit::Ok {
                    tell(&Report::Refused { reason: message });
                }
            }
            code
        }
        Err(e) => {
            let reason = format!("host {}: {e:#}", args.host);
            eprintln!("formation-host bridge: {reason}");
            tell(&Report::Refused { reason });
            BridgeExit::Failed
        }
    }
}

/// Writes `report` as one JSON line on stdout, for the orchestrator.
fn tell(report: &Report) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{}",
        serde_json::to_string(report).expect("a report serializes")
    );
    let _ = out.flush();
}

/// The share of a robot here that a robot on the host follows.
struct Down {
    _service: (PubSub<Share>, Event),
    rx: Subscriber<ipc::Service, Share, ()>,
}

/// The share of a robot on the host that robots here follow.
struct Up {
    _service: PubSub<Share>,
    tx: Outbox<Share>,
}

struct Bridge {
    bus: Bus,
    commands: (CommandService, Event),
    /// One command publisher per robot of the host, as each local agent has its own: the
    /// plant's queue of a publisher holds a few commands, not every robot's.
    commands_out: BTreeMap<u32, SliceOutbox<Command>>,
    wait: WaitMode,
    /// The robots on the host.
    ours: BTreeSet<u32>,
    down: BTreeMap<u32, Down>,
    up: BTreeMap<u32, Up>,
    /// Robots here whose shares a robot on the host follows (from the newest frame).
    needed_down: BTreeSet<u32>,
}

impl Bridge {
    fn run(args: &BridgeArgs) -> anyhow::Result<Exit> {
        let host = args.host.as_str();
        let keys = Keys::new(host, &args.sim);
        let text = std::fs::read_to_string(&args.scenario)
            .with_context(|| format!("cannot read {}", args.scenario.display()))?;
        let scenario = Scenario::from_toml(&text, &args.scenario.display().to_string())?;
        for id in &args.robots {
            if scenario.robot(*id).is_none() {
                return Ok(Exit(
                    BridgeExit::BadInput,
                    format!("robot {id} is not in {}", args.scenario.display()),
                ));
            }
        }
        // SIGINT/SIGTERM received; a second one while the host winds down quits at once.
        let stop = Arc::new(AtomicUsize::new(0));
        {
            let stop = stop.clone();
            ctrlc::set_handler(move || {
                stop.fetch_add(1, Ordering::Relaxed);
            })
            .context("cannot install the SIGINT/SIGTERM handler")?;
        }
        let stopped = || stop.load(Ordering::Relaxed) > 0;
        // The orchestrator's requests; its end (EOF) counts as the end of the run.
        let (control_tx, control_rx) = mpsc::channel::<Option<Control>>();
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                match serde_json::from_str::<Control>(&line) {
                    Ok(c) => {
                        if control_tx.send(Some(c)).is_err() {
                            return;
                        }
                    }
                    Err(e) => eprintln!("formation-host bridge: ignored a line on stdin: {e}"),
                }
            }
            let _ = control_tx.send(None);
        });

        // The plant's host's ports first: they must exist before the host's agents say hello.
        let names = ServiceNames::new(&args.sim);
        let bus = Bus::new(names.clone(), &names.bridge_node(host))?;
        let measurements = bus.measurements(Access::Open)?;
        let frame_rx = measurements
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the measurement subscriber")?;
        let commands = bus.commands(Access::Open)?;
        let commands_event = bus.commands_event(Access::Open)?;
        let mut me = Bridge {
            bus,
            commands: (commands, commands_event),
            commands_out: BTreeMap::new(),
            wait: args.wait,
            ours: args.robots.iter().copied().collect(),
            down: BTreeMap::new(),
            up: BTreeMap::new(),
            needed_down: BTreeSet::new(),
        };
        // The leaders elsewhere of the host's robots: subscribed before tick 0.
        for id in args.robots.clone() {
            me.command_port(id)?;
        }
        for r in &scenario.robots {
            if let Some(l) = r.leader.filter(|_| me.ours.contains(&r.id)) {
                if !me.ours.contains(&l) {
                    me.subscribe_down(l)?;
                }
            }
        }

        let creds = match args
            .pairing
            .dir()
            .and_then(|d| Credentials::load(&d, host, Role::Orchestrator))
        {
            Ok(c) => c,
            Err(e) => return Ok(Exit(BridgeExit::BadInput, format!("{e:#}"))),
        };
        let config = match args.zenoh.config(Side::Bridge, host, &creds) {
            Ok(c) => c,
            Err(e) => return Ok(Exit(BridgeExit::BadInput, format!("{e:#}"))),
        };
        let secrets = crate::secrets::new_run()?;
        let tag = secrets.bridge.clone();
        // The tag of every lockstep message, built once: cloning it per message shares its bytes.
        let tag_bytes = zenoh::bytes::ZBytes::from(tag.clone());
        let from_host = secrets.host.clone();
        let who = format!("formation-host bridge: host {host}");
        let mut ignored = Ignored::default();
        let z = zenoh::open(config)
            .wait()
            .map_err(zerr)
            .context("cannot open the zenoh session")?;
        let reports = z.declare_subscriber(keys.report()).wait().map_err(zerr)?;
        let daemon = z
            .liveliness()
            .declare_subscriber(Keys::daemon_token(host))
            .history(true)
            .wait()
            .map_err(zerr)?;
        let _token = z
            .liveliness()
            .declare_token(keys.bridge_token(&secrets.liveliness))
            .wait()
            .map_err(zerr)?;
        let frames_down = lockstep_publisher(&z, keys.frames())?;
        let shares_down = lockstep_publisher(&z, keys.shares_down())?;
        let commands_in = z.declare_subscriber(keys.commands()).wait().map_err(zerr)?;
        let shares_in = z
            .declare_subscriber(keys.shares_up())
            .wait()
            .map_err(zerr)?;

        // Find the daemon, then ask until it answers.
        let started = Instant::now();
        let where_ = args.zenoh.zenoh_config.as_ref().map_or_else(
            || {
                format!(
                    "at {}",
                    args.zenoh
                        .connect
                        .as_deref()
                        .unwrap_or(crate::zconf::DEFAULT_ENDPOINT)
                )
            },
            |f| format!("through {}", f.display()),
        );
        let not_found = || {
            Exit(
                BridgeExit::HostNotFound,
                format!(
                    "no daemon of host {host} answered within {} s {where_}: is `formation-host serve --name {host}` running there, with the host's half of this pairing (a certificate of another pairing, or an address the host's certificate does not name, fails the TLS handshake: `formation-host pair --host {host} --address ADDRESS`)?",
                    args.startup_timeout.as_secs_f64()
                ),
            )
        };
        loop {
            if stopped() {
                return Ok(Exit(BridgeExit::Ok, String::new()));
            }
            if started.elapsed() > args.startup_timeout {
                return Ok(not_found());
            }
            if let Ok(Some(s)) = daemon.recv_timeout(IDLE_CHECK) {
                if s.kind() == SampleKind::Put {
                    break;
                }
            }
        }
        let open = Open {
            sim: args.sim.clone(),
            nonce: u64::from(std::process::id()) << 32
                ^ started.elapsed().as_nanos() as u64
                ^ now_nanos(),
            schema: SCHEMA_VERSION,
            fingerprint: wire::fingerprint(),
            scenario: text,
            robots: args.robots.clone(),
            max_robots: args.max_robots,
            secrets,
        };
        let open_text = serde_json::to_string(&open)?;
        let mut asked: Option<Instant> = None;
        loop {
            if stopped() {
                let _ = z
                    .put(keys.control(), serde_json::to_string(&Control::End)?)
                    .attachment(tag.as_str())
                    .congestion_control(CongestionControl::Block)
                    .wait();
                return Ok(Exit(BridgeExit::Ok, String::new()));
            }
            if started.elapsed() > args.startup_timeout {
                return Ok(not_found());
            }
            if asked.is_none_or(|t| t.elapsed() >= ASK_EVERY) {
                z.put(Keys::open(host), open_text.clone())
                    .attachment(tag.as_str())
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(zerr)?;
                asked = Some(Instant::now());
            }
            let Ok(Some(s)) = reports.recv_timeout(IDLE_CHECK) else {
                continue;
            };
            if !carries(&s, &from_host) {
                ignored.count(&who, "report");
                continue;
            }
            match serde_json::from_slice::<Report>(&s.payload().to_bytes()) {
                Ok(Report::Refused { reason }) => return Ok(Exit(BridgeExit::Refused, reason)),
                Ok(r @ Report::Ready { .. }) => {
                    tell(&r);
                    break;
                }
                Ok(r) => tell(&r),
                Err(e) => eprintln!("formation-host bridge: ignored a report: {e}"),
            }
        }

        // Relay.
        let mut stopping: Option<Instant> = None;
        // The signals counted when the wind-down began.
        let mut signals_then = 0;
        let mut last_busy = Instant::now();
        let mut last_check = Instant::now();
        let mut warned = false;
        loop {
            let mut busy = false;
            while let Some(s) = frame_rx.receive().map_err(port_error)? {
                busy = true;
                let frame: FrameHeader = *s.user_header();
                me.on_frame(s.payload())?;
                let bytes = wire::frame_bytes(&frame, s.payload());
                drop(s);
                frames_down
                    .put(bytes)
                    .attachment(tag_bytes.clone())
                    .wait()
                    .map_err(zerr)?;
                if frame.flags & FRAME_STOP != 0 && stopping.is_none() {
                    // The run is over: the plant waits for every command publisher to close.
                    me.commands_out.clear();
                    me.up.clear();
                    stopping = Some(Instant::now());
                }
            }
            for (id, d) in &me.down {
                while let Some(s) = d.rx.receive().map_err(port_error)? {
                    busy = true;
                    if s.robot == *id && me.needed_down.contains(id) {
                        shares_down
                            .put(wire::bytes_of::<Share>(&s).to_vec())
                            .attachment(tag_bytes.clone())
                            .wait()
                            .map_err(zerr)?;
                    }
                }
            }
            while let Ok(Some(s)) = commands_in.try_recv() {
                busy = true;
                if !carries(&s, &from_host) {
                    ignored.count(&who, "command");
                    continue;
                }
                match wire::read::<Command>(&s.payload().to_bytes()) {
                    // Only the host's robots speak through it; the plant checks the rest.
                    Some(c) if me.ours.contains(&c.robot) => {
                        if let Some(out) = me.commands_out.get(&c.robot) {
                            out.send((), &[c])?;
                        }
                    }
                    _ => {
                        if !std::mem::replace(&mut warned, true) {
                            eprintln!("formation-host bridge: host {host}: dropped a command that is not one of its robots'");
                        }
                    }
                }
            }
            while let Ok(Some(s)) = shares_in.try_recv() {
                busy = true;
                if !carries(&s, &from_host) {
                    ignored.count(&who, "share");
                    continue;
                }
                match wire::read::<Share>(&s.payload().to_bytes()) {
                    Some(share) if me.ours.contains(&share.robot) => {
                        if stopping.is_none() {
                            me.publish_up(share)?;
                        }
                    }
                    _ => {
                        if !std::mem::replace(&mut warned, true) {
                            eprintln!("formation-host bridge: host {host}: dropped a share that is not one of its robots'");
                        }
                    }
                }
            }
            while let Ok(Some(s)) = reports.try_recv() {
                busy = true;
                if !carries(&s, &from_host) {
                    ignored.count(&who, "report");
                    continue;
                }
                match serde_json::from_slice::<Report>(&s.payload().to_bytes()) {
                    Ok(Report::Done) => {
                        if let Some(s) = ignored.summary() {
                            eprintln!("{who}: {s}");
                        }
                        tell(&Report::Done);
                        return Ok(Exit(BridgeExit::Ok, String::new()));
                    }
                    Ok(r) => tell(&r),
                    Err(e) => eprintln!("formation-host bridge: ignored a report: {e}"),
                }
            }
            if last_check.elapsed() >= IDLE_CHECK {
                last_check = Instant::now();
                while let Ok(Some(s)) = daemon.try_recv() {
                    if s.kind() == SampleKind::Delete {
                        return Ok(Exit(
                            BridgeExit::HostLost,
                            format!("host {host} is gone: its daemon withdrew from zenoh (it died, or the connection to it was lost)"),
                        ));
                    }
                }
                let signals = stop.load(Ordering::Relaxed);
                if stopping.is_some() && signals > signals_then {
                    return Ok(Exit(
                        BridgeExit::Failed,
                        format!("host {host} had not reported the end of its agents when told to quit; its daemon stops them when this bridge is gone"),
                    ));
                }
                let mut end = signals > 0;
                while let Ok(c) = control_rx.try_recv() {
                    match c {
                        Some(Control::Join(j)) => {
                            me.ours.insert(j.robot);
                            if stopping.is_none() {
                                me.command_port(j.robot)?;
                            }
                            if !me.ours.contains(&j.leader) {
                                me.subscribe_down(j.leader)?;
                            }
                            z.put(keys.control(), serde_json::to_string(&Control::Join(j))?)
                                .attachment(tag.as_str())
                                .congestion_control(CongestionControl::Block)
                                .wait()
                                .map_err(zerr)?;
                        }
                        Some(c @ Control::Signal { .. }) => {
                            z.put(keys.control(), serde_json::to_string(&c)?)
                                .attachment(tag.as_str())
                                .congestion_control(CongestionControl::Block)
                                .wait()
                                .map_err(zerr)?;
                        }
                        Some(Control::End) | None => end = true,
                    }
                }
                if stopping.is_none() {
                    signals_then = signals;
                }
                if end && stopping.is_none() {
                    z.put(keys.control(), serde_json::to_string(&Control::End)?)
                        .attachment(tag.as_str())
                        .congestion_control(CongestionControl::Block)
                        .wait()
                        .map_err(zerr)?;
                    me.commands_out.clear();
                    me.up.clear();
                    stopping = Some(Instant::now());
                }
                if stopping.is_some_and(|t| t.elapsed() > GRACE * 3) {
                    return Ok(Exit(
                        BridgeExit::Failed,
                        format!(
                            "host {host} did not report the end of its agents within {} s",
                            (GRACE * 3).as_secs()
                        ),
                    ));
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
    }

    /// The command publisher of robot `id` of the host.
    fn command_port(&mut self, id: u32) -> anyhow::Result<()> {
        if self.commands_out.contains_key(&id) {
            return Ok(());
        }
        let tx = self
            .commands
            .0
            .publisher_builder()
            .initial_max_slice_len(1)
            .create()
            .map_err(port_error)
            .with_context(|| format!("cannot create robot {id}'s command publisher"))?;
        let out = SliceOutbox::new(tx, &self.commands.1, self.wait, &self.bus.names.commands())?;
        self.commands_out.insert(id, out);
        Ok(())
    }

    /// Subscribes to the share of robot `id` (a robot here) for the host's followers.
    fn subscribe_down(&mut self, id: u32) -> anyhow::Result<()> {
        if self.down.contains_key(&id) || id as usize >= MAX_ROBOTS {
            return Ok(());
        }
        let service = self.bus.share(id, Access::Open)?;
        let event = self.bus.share_event(id, Access::Open)?;
        let rx = service
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .with_context(|| format!("cannot subscribe to robot {id}'s share"))?;
        self.down.insert(
            id,
            Down {
                _service: (service, event),
                rx,
            },
        );
        Ok(())
    }

    /// Publishes a share of a robot of the host to its followers here.
    fn publish_up(&mut self, share: Share) -> anyhow::Result<()> {
        let id = share.robot;
        if !self.up.contains_key(&id) {
            let service = self.bus.share(id, Access::Open)?;
            let event = self.bus.share_event(id, Access::Open)?;
            let tx = service
                .publisher_builder()
                .create()
                .map_err(port_error)
                .with_context(|| format!("cannot publish robot {id}'s share"))?;
            let tx = Outbox::new(tx, &event, self.wait, &self.bus.names.share(id))?;
            self.up.insert(
                id,
                Up {
                    _service: service,
                    tx,
                },
            );
        }
        self.up[&id].tx.send(share)?;
        Ok(())
    }

    /// Before a frame of `entries` goes down: which robots here the host's robots follow,
    /// subscribed.
    fn on_frame(&mut self, entries: &[RobotMeasurement]) -> anyhow::Result<()> {
        self.needed_down.clear();
        for (i, slot) in entries.iter().enumerate() {
            if slot.active == 0 || !self.ours.contains(&(i as u32)) {
                continue;
            }
            for l in [slot.leader, slot.next_leader] {
                if l != NO_ROBOT && !self.ours.contains(&l) {
                    self.needed_down.insert(l);
                    self.subscribe_down(l)?;
                }
            }
        }
        Ok(())
    }
}

fn now_nanos() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}
