//! One robot's agent over iceoryx2: it drives the robot's side of the tick core
//! ([`lockstep::Agent`], docs/model.md §7, steps 2 and 3) with the frames, shares and commands of
//! the bus. The order inside a tick is the core's; this file only moves bytes.
//!
//! Its ports ([`Ports`]: the services an agent opens, its hello, its waits, its checks of the
//! plant's frames) are public for the bench's bare baseline (`orchestrator bench --transport
//! bare`), whose agents run them without a controller, so that the two rows differ by the
//! stack only.

use std::collections::HashMap;
use std::rc::{Rc, Weak};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::codes::CommandKind;
use bus_types::outbox::{Outbox, SliceOutbox};
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::wait::Waiter;
use bus_types::{
    Bus, Command, FrameHeader, GroupJoin, JoinSlot, RobotMeasurement, ServiceNames, Share,
    WaitMode, SCHEMA_VERSION,
};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, AllocationStrategy, CallbackProgression, PortFactory as _};
use lockstep::Agent;

/// How often an agent not yet in a frame repeats its hello.
pub const HELLO_EVERY: Duration = Duration::from_millis(50);

/// How long an agent not yet in a frame sleeps between looks for it: the first frame is seen
/// at most this late, once, and the agents of a large start, waiting together for the last of
/// them, leave the cores to the processes still starting (400 agents at a nap of 1 ms woke
/// 400,000 times a second: a third of the start's CPU time in `nanosleep` and the scheduler).
const HELLO_NAP: Duration = Duration::from_millis(10);

/// The plant refused this agent: another process answers for its robot (its hello came
/// first), so this one is a stray. It sent no share and no command.
#[derive(Debug, thiserror::Error)]
#[error("simulation `{sim}` already has an agent for robot {robot}: pid {owner} answers for it (its hello came first); this one sent nothing and exits")]
pub struct Refused {
    /// The `--sim` name.
    pub sim: String,
    /// The robot.
    pub robot: u32,
    /// The pid that answers for it.
    pub owner: u32,
}

/// Why the agent's loop ends.
pub enum End {
    /// The plant's stop frame, a signal: a normal end.
    Stopped,
    /// A failure.
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for End {
    fn from(e: anyhow::Error) -> Self {
        End::Failed(e)
    }
}

impl From<bus_types::BusError> for End {
    fn from(e: bus_types::BusError) -> Self {
        End::Failed(e.into())
    }
}

/// The subscription to a leader's share, one per process and leader: the robots of a group
/// that follow the same leader read it through one port.
pub struct LeaderPort {
    id: u32,
    _service: (PubSub<Share>, Event),
    rx: Subscriber<ipc::Service, Share, ()>,
    waiter: Waiter,
    /// Whether a bad share was logged already.
    warned: std::cell::Cell<bool>,
    /// The newest share taken, for the other followers of this process in the same tick.
    last: std::cell::Cell<Option<Share>>,
}

/// The leader ports of a process, by leader id: a port is shared while a robot holds it.
type LeaderPorts = HashMap<u32, Weak<LeaderPort>>;

/// The port to leader `id`'s share: the one of this process if a robot holds it, else a new one.
fn leader_port(
    ports: &mut LeaderPorts,
    bus: &Bus,
    id: u32,
    wait: WaitMode,
) -> anyhow::Result<Rc<LeaderPort>> {
    if let Some(p) = ports.get(&id).and_then(Weak::upgrade) {
        return Ok(p);
    }
    let p = Rc::new(LeaderPort::open(bus, id, wait)?);
    ports.insert(id, Rc::downgrade(&p));
    Ok(p)
}

impl LeaderPort {
    /// Opens robot `id`'s share services and subscribes to its share.
    pub fn open(bus: &Bus, id: u32, wait: WaitMode) -> anyhow::Result<Self> {
        let service = bus.share(id, Access::Open)?;
        let event = bus.share_event(id, Access::Open)?;
        let rx = service
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .with_context(|| format!("cannot subscribe to robot {id}'s share"))?;
        let waiter = Waiter::new(wait, listener(&event, wait)?);
        Ok(Self {
            id,
            _service: (service, event),
            rx,
            waiter,
            warned: std::cell::Cell::new(false),
            last: std::cell::Cell::new(None),
        })
    }
}

/// A listener on event service `e` in wait mode `wait`: one for [`WaitMode::Block`], none for
/// the spinning modes (which take no notifications).
pub fn listener(
    e: &Event,
    wait: WaitMode,
) -> anyhow::Result<Option<iceoryx2::port::listener::Listener<ipc::Service>>> {
    Ok(match wait {
        WaitMode::Block => Some(e.listener_builder().create().map_err(port_error)?),
        WaitMode::Spin | WaitMode::SpinNap { .. } => None,
    })
}

/// An agent process's ports on the services the orchestrator created: the measurements it
/// reads (and waits on) and its commands it publishes, for all of its robots, and for each robot
/// its share and its leader's ([`RobotPorts`]).
pub struct Ports {
    /// This process's robots, in the order they were opened.
    robots: Vec<RobotPorts>,
    /// Each of those robots' index, by id: a leader among them is read in this process.
    own: HashMap<u32, usize>,
    /// The subscriptions to the leaders elsewhere, shared by the robots that follow them.
    leaders: LeaderPorts,
    measurements: FrameService,
    _services: (CommandService, Vec<Event>),
    frame_rx: Subscriber<ipc::Service, [RobotMeasurement], FrameHeader>,
    frame_wait: Waiter,
    /// The wait for the process's first frame, while none of its robots is admitted.
    hello_wait: Waiter,
    commands_out: SliceOutbox<Command>,
    /// The run's plant: the publisher of the first frame this agent took.
    plant: PlantPort,
    wait: WaitMode,
}

/// One robot's ports: its share it publishes, its leader's it reads.
pub struct RobotPorts {
    /// The robot.
    id: u32,
    service: (PubSub<Share>, Event),
    shares_out: Outbox<Share>,
    /// The leader's share this robot reads now.
    leader_rx: Option<Rc<LeaderPort>>,
    /// The share of the leader it follows from the next tick on (a reassignment).
    next_leader_rx: Option<Rc<LeaderPort>>,
}

/// One tick's frame as an agent process sees it: the header and its robots' entries, in the
/// order of its robots.
#[derive(Debug, Default, Clone)]
pub struct Frame {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t_s: f64,
    /// The frame's flags ([`FRAME_STOP`]).
    pub flags: u32,
    /// Entry of each of the process's robots (all zeros in a stop frame).
    pub entries: Vec<RobotMeasurement>,
}

/// Which publisher of the measurement service is this run's plant.
///
/// The service admits one publisher, so a second plant cannot even publish; this is the
/// agent's own check on top. It remembers the publisher of the first frame it takes (iceoryx2
/// stamps every sample with its publisher's id, which a process cannot forge through the API)
/// and from then on acts only on that publisher's frames, and takes that publisher's going
/// away for the plant's death. A run token would do the same but would have to reach every
/// agent (a flag, visible to every process of the user) and every frame (a layout change); the
/// publisher id costs nothing and comes with every sample. What it cannot tell is which of two
/// publishers comes first; with one publisher allowed, there is no second.
#[derive(Default)]
struct PlantPort {
    id: std::cell::Cell<Option<UniquePublisherId>>,
    /// Whether a frame of another publisher was reported already.
    warned: std::cell::Cell<bool>,
    /// Whether the service had a publisher once (before the first frame is taken).
    seen: std::cell::Cell<bool>,
}

impl PlantPort {
    /// Whether a frame of publisher `origin` is the plant's: the first one taken is, and then
    /// only frames of the same publisher are. Another's is reported once.
    fn is_plant(&self, robot: u32, origin: UniquePublisherId) -> bool {
        match self.id.get() {
            None => {
                self.id.set(Some(origin));
                true
            }
            Some(id) if id == origin => true,
            Some(_) => {
                if !self.warned.replace(true) {
                    eprintln!(
                        "robot {robot}: ignored a frame of another publisher than the run's plant (a second plant?)"
                    );
                }
                false
            }
        }
    }

    /// Whether the plant is gone: its publisher left the service (or, before the first frame,
    /// the service had a publisher and has none now).
    fn is_gone(&self, service: &FrameService) -> bool {
        let (mut any, mut ours) = (false, false);
        service.dynamic_config().list_publishers(|p| {
            any = true;
            ours |= self.id.get() == Some(p.publisher_id);
            CallbackProgression::Continue
        });
        self.seen.set(self.seen.get() | any);
        match self.id.get() {
            Some(_) => !ours,
            None => self.seen.get() && !any,
        }
    }
}

impl Ports {
    /// Opens the services of robots `robots` (each with its leader at its start, if any) on
    /// `bus` and their ports, in wait mode `wait`, subscribing to each leader's share.
    pub fn open(bus: &Bus, robots: &[(u32, Option<u32>)], wait: WaitMode) -> anyhow::Result<Self> {
        let measurements = bus.measurements(Access::Open)?;
        let measurements_event = bus.measurements_event(Access::Open)?;
        let commands = bus.commands(Access::Open)?;
        let commands_event = bus.commands_event(Access::Open)?;
        let frame_rx = measurements
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the measurement subscriber")?;
        let frame_wait = Waiter::new(wait, listener(&measurements_event, wait)?);
        // A group's sample grows by a command when it takes a joiner (`add-follower
        // --into-group`): its publisher may reallocate; one robot's never does.
        let strategy = match robots.len() {
            0 | 1 => AllocationStrategy::Static,
            _ => AllocationStrategy::PowerOfTwo,
        };
        let command_tx = commands
            .publisher_builder()
            .initial_max_slice_len(robots.len().max(1))
            .allocation_strategy(strategy)
            .create()
            .map_err(port_error)
            .context("cannot create the command publisher")?;
        let commands_out =
            SliceOutbox::new(command_tx, &commands_event, wait, &bus.names.commands())?;
        let own: HashMap<u32, usize> = robots.iter().enumerate().map(|(i, r)| (r.0, i)).collect();
        let mut leaders = LeaderPorts::new();
        let robots = robots
            .iter()
            .map(|&(id, leader)| {
                let leader = leader.filter(|l| !own.contains_key(l));
                RobotPorts::open(bus, id, leader, wait, &mut leaders)
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            robots,
            own,
            leaders,
            measurements,
            _services: (commands, vec![measurements_event, commands_event]),
            frame_rx,
            frame_wait,
            hello_wait: Waiter::patient(HELLO_NAP),
            commands_out,
            plant: PlantPort::default(),
            wait,
        })
    }

    /// Opens the ports of robot `id` (with leader `leader`), a joiner this process runs from
    /// now on, after its other robots; returns its index.
    pub fn add_robot(&mut self, bus: &Bus, id: u32, leader: u32) -> anyhow::Result<usize> {
        let leader = Some(leader).filter(|l| !self.own.contains_key(l));
        let r = RobotPorts::open(bus, id, leader, self.wait, &mut self.leaders)?;
        self.robots.push(r);
        self.own.insert(id, self.robots.len() - 1);
        Ok(self.robots.len() - 1)
    }

    /// The index of robot `id` among this process's robots, if it is one of them.
    pub fn own(&self, id: u32) -> Option<usize> {
        self.own.get(&id).copied()
    }

    /// Follows the plant's view of robot `i`'s leader (`i` in the order of the robots): subscribes
    /// one tick ahead to a leader it will have from the next tick on, and switches when that
    /// tick comes. A leader run by this process needs no subscription: its share is handed over
    /// here.
    pub fn track_leader(
        &mut self,
        bus: &Bus,
        i: usize,
        entry: &RobotMeasurement,
    ) -> anyhow::Result<()> {
        let wait = self.wait;
        let (own, leaders) = (&self.own, &mut self.leaders);
        let r = &mut self.robots[i];
        let elsewhere = |id: u32| (id != NO_ROBOT && !own.contains_key(&id)).then_some(id);
        let now = elsewhere(entry.leader);
        let next = elsewhere(entry.next_leader);
        if now != r.leader_rx.as_ref().map(|l| l.id) {
            r.leader_rx = match (now, r.next_leader_rx.take()) {
                (Some(id), Some(p)) if p.id == id => Some(p),
                (Some(id), _) => Some(leader_port(leaders, bus, id, wait)?),
                (None, _) => None,
            };
        }
        if next != now && next != r.next_leader_rx.as_ref().map(|l| l.id) {
            r.next_leader_rx = next
                .map(|id| leader_port(leaders, bus, id, wait))
                .transpose()?;
        }
        Ok(())
    }

    /// Publishes the commands of this tick, one per robot that answers it, as one sample
    /// (and, in block mode, wakes the plant).
    pub fn send_commands(&self, commands: &[Command]) -> anyhow::Result<()> {
        Ok(self.commands_out.send((), commands)?)
    }

    /// Publishes robot `i`'s share `s` (and, in block mode, wakes its followers) if another
    /// process subscribes to it. A follower subscribes before it needs a share (before its
    /// hello, and a tick ahead of a new leader), and a share sent before a subscriber exists
    /// reaches it no more than one not sent; a follower in this process is handed the share
    /// without the bus. So a robot whose followers all run here sends nothing: 3 robots in one
    /// process, 4.0-4.7 to 2.8-3.6 µs a tick (p50; BENCHMARKS.md, "2026-12-22, later").
    pub fn send_share(&self, i: usize, s: Share) -> anyhow::Result<()> {
        let r = &self.robots[i];
        if r.service.0.dynamic_config().number_of_subscribers() == 0 {
            return Ok(());
        }
        Ok(r.shares_out.send(s)?)
    }

    /// The next frame of the run's plant, with the entries of this process's robots. Until
    /// each robot is admitted (`admitted[i]`) it repeats that robot's hello every
    /// [`HELLO_EVERY`]. A signal (`stop`) ends the wait, and so does the plant's going away.
    /// The frame is written into `frame`, whose entries are reused tick after tick (no
    /// allocation per tick).
    pub fn next_frame(
        &self,
        admitted: &[bool],
        stop: &AtomicBool,
        frame: &mut Frame,
    ) -> Result<(), End> {
        // Built only while not admitted: `process::id` is a system call, too dear per tick.
        let hellos: Vec<Command> = match admitted.iter().all(|a| *a) {
            true => Vec::new(),
            false => {
                let pid = std::process::id();
                self.robots
                    .iter()
                    .zip(admitted)
                    .filter(|(_, a)| !**a)
                    .map(|(r, _)| Command {
                        robot: r.id,
                        kind: CommandKind::Hello.as_u32(),
                        pid,
                        schema: SCHEMA_VERSION,
                        ..Command::default()
                    })
                    .collect()
            }
        };
        let first = self.robots.first().map_or(0, |r| r.id);
        let mut last_hello: Option<Instant> = None;
        // Until the first of its robots is admitted, the process's first frame may be a long way
        // off (the plant waits for every robot's hello): nap, do not spin, through it. A group
        // waiting for a joiner's admission is in the lockstep already and keeps its wait.
        let waiter = match admitted.iter().any(|a| *a) {
            true => &self.frame_wait,
            false => &self.hello_wait,
        };
        waiter.wait(
            || -> Result<Option<_>, End> {
                if !hellos.is_empty() && last_hello.is_none_or(|t| t.elapsed() >= HELLO_EVERY) {
                    self.send_commands(&hellos)?;
                    last_hello = Some(Instant::now());
                }
                while let Some(s) = self.frame_rx.receive().map_err(port_error)? {
                    if self.plant.is_plant(first, s.origin()) {
                        let f = s.user_header();
                        frame.tick = f.tick;
                        frame.t_s = f.t_s;
                        frame.flags = f.flags;
                        frame
                            .entries
                            .resize(self.robots.len(), RobotMeasurement::default());
                        if f.flags & FRAME_STOP != 0 {
                            frame.entries.fill(RobotMeasurement::default());
                            return Ok(Some(()));
                        }
                        let entries = s.payload();
                        for (e, r) in frame.entries.iter_mut().zip(&self.robots) {
                            *e = *entries.get(r.id as usize).ok_or_else(|| {
                                End::Failed(anyhow!(
                                    "robot id {} is above this simulation's limit: it holds robot ids 0 to {} (spawn --max-robots)",
                                    r.id,
                                    entries.len().saturating_sub(1)
                                ))
                            })?;
                        }
                        return Ok(Some(()));
                    }
                }
                Ok(None)
            },
            || {
                if stop.load(Ordering::Relaxed) {
                    return Err(End::Stopped);
                }
                // A plant that went away (or was killed and cleaned up) ends this agent too.
                if self.plant.is_gone(&self.measurements) {
                    return Err(End::Failed(anyhow!("the plant is gone")));
                }
                Ok(())
            },
            |e| End::Failed(anyhow!("measurement listener failed: {e}")),
        )
    }

    /// Robot `i`'s leader's share of tick `k`. A signal (`stop`) or the plant's stop frame ends
    /// the wait.
    pub fn leader_share(&self, i: usize, k: u64, stop: &AtomicBool) -> Result<Share, End> {
        let robot = self.robots[i].id;
        let LeaderPort {
            id,
            rx,
            waiter,
            warned,
            last,
            ..
        } = &**self.robots[i]
            .leader_rx
            .as_ref()
            .ok_or_else(|| anyhow!("robot {robot}: tick {k}: no leader to follow"))?;
        // Another follower of this process took it already.
        if let Some(s) = last.get().filter(|s| s.tick == k) {
            return Ok(s);
        }
        waiter.wait(
            || -> Result<Option<_>, End> {
                while let Some(s) = rx.receive().map_err(port_error)? {
                    let p = s.payload();
                    if p.robot != *id {
                        if !warned.replace(true) {
                            eprintln!(
                                "robot {robot}: ignored a share on robot {id}'s link that says it is robot {}'s",
                                p.robot
                            );
                        }
                        continue;
                    }
                    if p.tick == k {
                        last.set(Some(*p));
                        return Ok(Some(*p));
                    }
                }
                Ok(None)
            },
            || {
                if stop.load(Ordering::Relaxed) {
                    return Err(End::Stopped);
                }
                // While the leader is silent the plant may have stopped the run.
                if let Some(s) = self.frame_rx.receive().map_err(port_error)? {
                    let stop = s.user_header().flags & FRAME_STOP != 0;
                    if stop && self.plant.is_plant(robot, s.origin()) {
                        return Err(End::Stopped);
                    }
                }
                Ok(())
            },
            |e| End::Failed(anyhow!("share listener failed: {e}")),
        )
    }
}

impl RobotPorts {
    /// Opens robot `robot`'s share services, its publisher, and the subscription to the share
    /// of `leader` (its leader at its start, if any).
    fn open(
        bus: &Bus,
        robot: u32,
        leader: Option<u32>,
        wait: WaitMode,
        leaders: &mut LeaderPorts,
    ) -> anyhow::Result<Self> {
        let share = bus.share(robot, Access::Open)?;
        let share_event = bus.share_event(robot, Access::Open)?;
        let share_tx = share
            .publisher_builder()
            .create()
            .map_err(port_error)
            .with_context(|| format!("cannot create robot {robot}'s share publisher"))?;
        let shares_out = Outbox::new(share_tx, &share_event, wait, &bus.names.share(robot))?;
        let leader_rx = leader
            .map(|l| leader_port(leaders, bus, l, wait))
            .transpose()?;
        Ok(Self {
            id: robot,
            service: (share, share_event),
            shares_out,
            leader_rx,
            next_leader_rx: None,
        })
    }
}

/// "robot 3", or "robots 3-5": who a process of `robots` answers for, in messages.
pub fn robots_text(robots: &[u32]) -> String {
    match robots {
        [one] => format!("robot {one}"),
        many => format!("robots {}", bus_types::text::ids(many)),
    }
}

/// Runs the robots of `agents` (each with its leader at its start, if any) in this process
/// until the plant stops the run or every one of them has left it: one robot per process, as
/// the paper's design has it, or a group. Each robot keeps its own controller, state, link and
/// share. The process takes one frame a tick and publishes every robot's share before it reads
/// any leader's; a follower elsewhere reads the share over the bus, a follower in this process
/// is handed the very bytes that were published. It answers with one sample holding every
/// robot's command. A leader's share is subscribed to before the hello, so that the share of
/// the robot's first tick cannot be missed.
///
/// Fails with [`Refused`] when another process answers for one of the robots.
pub fn run_on_bus(
    names: &ServiceNames,
    agents: Vec<(Agent, Option<u32>)>,
    wait: WaitMode,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    run_group_on_bus(names, agents, wait, stop, None)
}

/// Builds the agent of a joiner handed to a running group (`add-follower --into-group`): robot
/// `id` in slot `slot`, as a joiner's own process builds it from its command line. An error
/// names the rule the joiner broke.
pub type MakeJoiner<'a> = &'a mut dyn FnMut(u32, JoinSlot) -> Result<Agent, String>;

/// The joiners handed to this group's process ([`GroupJoin`]s of its pid).
struct GroupJoins {
    _service: bus_types::services::PubSub<GroupJoin>,
    rx: Subscriber<ipc::Service, GroupJoin, ()>,
    pid: u32,
}

impl GroupJoins {
    /// Subscribes to the orchestrator's joiners for groups; `None` where the run has no such
    /// service (a host of other robots: only the orchestrator's host hands joiners to groups).
    fn open(bus: &Bus, pid: u32) -> anyhow::Result<Option<Self>> {
        let service = match bus.group_joins(Access::Open) {
            Ok(s) => s,
            Err(bus_types::BusError::DoesNotExist(_)) => return Ok(None),
            Err(e) => return Err(e.into()),
        };
        let rx = service
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot subscribe to the joiners for groups")?;
        Ok(Some(Self {
            _service: service,
            rx,
            pid,
        }))
    }

    /// The joiners handed to this process since the last call.
    fn take(&self) -> anyhow::Result<Vec<GroupJoin>> {
        let mut out = Vec::new();
        while let Some(s) = self.rx.receive().map_err(port_error)? {
            if s.payload().pid == self.pid {
                out.push(*s.payload());
            }
        }
        Ok(out)
    }
}

/// [`run_on_bus`] for a group that can take joiners while it runs: with `make`, a process of
/// several robots takes the joiners the orchestrator hands it (`add-follower --into-group`),
/// each at a tick boundary of its own: it builds the joiner's agent, opens its share and its
/// leader's (before the hello, as a joiner's own process does) and says hello for it until the
/// plant admits it.
pub fn run_group_on_bus(
    names: &ServiceNames,
    agents: Vec<(Agent, Option<u32>)>,
    wait: WaitMode,
    stop: &AtomicBool,
    mut make: Option<MakeJoiner<'_>>,
) -> anyhow::Result<()> {
    let robots: Vec<(u32, Option<u32>)> = agents.iter().map(|(a, l)| (a.robot(), *l)).collect();
    let mut ids: Vec<u32> = robots.iter().map(|r| r.0).collect();
    let first = *ids
        .first()
        .ok_or_else(|| anyhow!("an agent process without a robot"))?;
    let mut agents: Vec<Agent> = agents.into_iter().map(|(a, _)| a).collect();
    let bus = Bus::for_one_of_many(names.clone(), &names.agent_node(first))?;
    let mut ports = Ports::open(&bus, &robots, wait)?;
    let pid = std::process::id();
    let joins = match (&make, ids.len()) {
        (Some(_), 2..) => GroupJoins::open(&bus, pid)?,
        _ => None,
    };
    let n = agents.len();
    let mut admitted = vec![false; n];
    // Whether robot `i` is in the tick: admitted and not left.
    let mut active = vec![false; n];
    let mut measured: Vec<Option<lockstep::RobotMeasurement>> = vec![None; n];
    // Each robot's share of the tick, as it went on the bus: a follower here reads its leader's
    // from it, the same bytes a follower elsewhere receives.
    let mut shares: Vec<Option<Share>> = vec![None; n];
    let mut commands: Vec<Command> = Vec::with_capacity(n);
    let mut frame = Frame::default();
    let result = (|| -> Result<(), End> {
        loop {
            // Joiners handed to this group, between two ticks: in from the frame after their
            // hello.
            if let (Some(joins), Some(make)) = (&joins, make.as_mut()) {
                for j in joins.take()? {
                    if ports.own(j.robot).is_some() {
                        continue;
                    }
                    let agent = match make(j.robot, j.slot()) {
                        Ok(a) => a,
                        Err(e) => {
                            // The orchestrator drops the join when no hello comes.
                            eprintln!("robot {}: error: {e}", j.robot);
                            continue;
                        }
                    };
                    ports.add_robot(&bus, j.robot, j.leader)?;
                    agents.push(agent);
                    ids.push(j.robot);
                    admitted.push(false);
                    active.push(false);
                    measured.push(None);
                    shares.push(None);
                }
            }
            let n = agents.len();
            ports.next_frame(&admitted, stop, &mut frame)?;
            if frame.flags & FRAME_STOP != 0 {
                return Err(End::Stopped);
            }
            let k = frame.tick;
            // 1. Every robot's entry; the share of every robot in the tick, first: followers,
            // here and elsewhere, need it for this same tick.
            for i in 0..n {
                let entry = &frame.entries[i];
                let robot = ids[i];
                measured[i] = None;
                shares[i] = None;
                if entry.active == 0 {
                    if active[i] {
                        eprintln!("robot {robot}: left the simulation before tick {k}");
                        active[i] = false;
                    }
                    continue;
                }
                // A frame names who answers for each robot; an agent that is not the one is a
                // stray (a second `agent --robot ID` by hand) and must not act on its behalf.
                if entry.owner_pid != 0 && entry.owner_pid != pid {
                    return Err(End::Failed(
                        Refused {
                            sim: names.sim().to_string(),
                            robot,
                            owner: entry.owner_pid,
                        }
                        .into(),
                    ));
                }
                admitted[i] = true;
                active[i] = true;
                ports.track_leader(&bus, i, entry)?;
                let m = lockstep::RobotMeasurement::from_wire(robot, entry);
                let share = lockstep::wire::share_to_wire(k, robot, &agents[i].share(k, &m));
                ports.send_share(i, share)?;
                shares[i] = Some(share);
                measured[i] = Some(m);
            }
            // Every robot that was in the run has left it: this process is done.
            if admitted.iter().all(|a| *a) && !active.iter().any(|a| *a) {
                return Err(End::Stopped);
            }
            // 2. Each robot's leader's share, and its command.
            commands.clear();
            for i in 0..n {
                let Some(m) = &measured[i] else { continue };
                let leader_share = match Agent::leader(m) {
                    Some(leader) => {
                        let wire = match ports.own(leader) {
                            Some(j) => shares[j].ok_or_else(|| {
                                anyhow!(
                                    "robot {}: tick {k}: its leader {leader} is not in the tick",
                                    ids[i]
                                )
                            })?,
                            None => ports.leader_share(i, k, stop)?,
                        };
                        Some(lockstep::wire::share_from_wire(&wire))
                    }
                    None => None,
                };
                let command =
                    agents[i]
                        .step(k, frame.t_s, m, leader_share)
                        .map_err(|e| match n {
                            1 => anyhow!("tick {k}: {e}"),
                            _ => anyhow!("robot {}: tick {k}: {e}", ids[i]),
                        })?;
                commands.push(command.to_wire(pid));
            }
            if !commands.is_empty() {
                ports.send_commands(&commands)?;
            }
        }
    })();
    match result {
        Ok(()) | Err(End::Stopped) => Ok(()),
        Err(End::Failed(e)) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ServiceName;

    /// The publisher of the first frame is the plant; another's frames are not, and the plant
    /// is gone when its publisher leaves, even with another one there. (The orchestrator's
    /// service admits one publisher; this test makes one that admits two, as a service made by
    /// something else might.)
    #[test]
    fn only_the_first_frames_publisher_is_the_plant_until_it_leaves() {
        let names = ServiceNames::new(&format!("origin-test-{}", std::process::id()));
        let bus = Bus::new(names.clone(), "formation/origin-test").unwrap();
        let service = bus
            .node
            .service_builder(&ServiceName::new(&names.measurements()).unwrap())
            .publish_subscribe::<[RobotMeasurement]>()
            .user_header::<FrameHeader>()
            .max_publishers(2)
            .create()
            .unwrap();
        let plant = PlantPort::default();
        assert!(!plant.is_gone(&service), "no publisher yet: not gone");
        let a = service.publisher_builder().create().unwrap();
        let b = service.publisher_builder().create().unwrap();
        assert!(plant.is_plant(0, a.id()), "the first frame's publisher");
        assert!(!plant.is_plant(0, b.id()));
        assert!(plant.is_plant(0, a.id()));
        assert!(!plant.is_gone(&service));
        drop(a);
        assert!(
            plant.is_gone(&service),
            "its plant left; another publisher is no plant"
        );
        drop(b);
        let fresh = PlantPort::default();
        let c = service.publisher_builder().create().unwrap();
        assert!(!fresh.is_gone(&service));
        drop(c);
        assert!(
            fresh.is_gone(&service),
            "a publisher seen before any frame, gone now"
        );
    }
}
