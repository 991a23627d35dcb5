//! One robot's agent over iceoryx2: it drives the robot's side of the tick core
//! ([`lockstep::Agent`], docs/model.md §7, steps 2 and 3) with the frames, shares and commands of
//! the bus. The order inside a tick is the core's; this file only moves bytes.
//!
//! Its ports ([`Ports`]: the services an agent opens, its hello, its waits, its checks of the
//! plant's frames) are public for the bench's bare baseline (`orchestrator bench --transport
//! bare`), whose agents run them without a controller, so that the two rows differ by the
//! stack only.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::codes::CommandKind;
use bus_types::outbox::{Outbox, SliceOutbox};
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::wait::Waiter;
use bus_types::{
    Bus, Command, FrameHeader, RobotMeasurement, ServiceNames, Share, WaitMode, SCHEMA_VERSION,
};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, CallbackProgression, PortFactory as _};
use lockstep::Agent;

/// How often an agent not yet in a frame repeats its hello.
pub const HELLO_EVERY: Duration = Duration::from_millis(50);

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

/// The subscription to a leader's share.
pub struct LeaderPort {
    id: u32,
    _service: (PubSub<Share>, Event),
    rx: Subscriber<ipc::Service, Share, ()>,
    waiter: Waiter,
    /// Whether a bad share was logged already.
    warned: std::cell::Cell<bool>,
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

/// An agent's ports on the services the orchestrator created: the measurements it reads (and
/// waits on), its commands and its share it publishes, its leader's share it reads.
pub struct Ports {
    /// This agent's robot.
    robot: u32,
    measurements: FrameService,
    _services: (CommandService, PubSub<Share>, Vec<Event>),
    frame_rx: Subscriber<ipc::Service, [RobotMeasurement], FrameHeader>,
    frame_wait: Waiter,
    commands_out: SliceOutbox<Command>,
    shares_out: Outbox<Share>,
    /// The leader's share this robot reads now.
    leader_rx: Option<LeaderPort>,
    /// The share of the leader it follows from the next tick on (a reassignment).
    next_leader_rx: Option<LeaderPort>,
    /// The run's plant: the publisher of the first frame this agent took.
    plant: PlantPort,
    wait: WaitMode,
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
    /// Opens the services of robot `robot` on `bus` and its ports, in wait mode `wait`, and
    /// subscribes to the share of `leader` (its leader at its start, if any).
    pub fn open(
        bus: &Bus,
        robot: u32,
        leader: Option<u32>,
        wait: WaitMode,
    ) -> anyhow::Result<Self> {
        let listener = |e: &Event| listener(e, wait);
        let measurements = bus.measurements(Access::Open)?;
        let measurements_event = bus.measurements_event(Access::Open)?;
        let commands = bus.commands(Access::Open)?;
        let commands_event = bus.commands_event(Access::Open)?;
        let share = bus.share(robot, Access::Open)?;
        let share_event = bus.share_event(robot, Access::Open)?;
        let frame_rx = measurements
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the measurement subscriber")?;
        let frame_wait = Waiter::new(wait, listener(&measurements_event)?);
        let command_tx = commands
            .publisher_builder()
            .initial_max_slice_len(1)
            .create()
            .map_err(port_error)
            .context("cannot create the command publisher")?;
        let commands_out =
            SliceOutbox::new(command_tx, &commands_event, wait, &bus.names.commands())?;
        let share_tx = share
            .publisher_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the share publisher")?;
        let shares_out = Outbox::new(share_tx, &share_event, wait, &bus.names.share(robot))?;
        let events = vec![measurements_event, commands_event, share_event];
        let leader_rx = leader.map(|l| LeaderPort::open(bus, l, wait)).transpose()?;
        Ok(Self {
            robot,
            measurements,
            _services: (commands, share, events),
            frame_rx,
            frame_wait,
            commands_out,
            shares_out,
            leader_rx,
            next_leader_rx: None,
            plant: PlantPort::default(),
            wait,
        })
    }

    /// Follows the plant's view of this robot's leader: subscribes one tick ahead to a leader
    /// it will have from the next tick on, and switches when that tick comes.
    pub fn track_leader(&mut self, bus: &Bus, slot: &RobotMeasurement) -> anyhow::Result<()> {
        let now = (slot.leader != NO_ROBOT).then_some(slot.leader);
        let next = (slot.next_leader != NO_ROBOT).then_some(slot.next_leader);
        if now != self.leader_rx.as_ref().map(|l| l.id) {
            self.leader_rx = match (now, self.next_leader_rx.take()) {
                (Some(id), Some(p)) if p.id == id => Some(p),
                (Some(id), _) => Some(LeaderPort::open(bus, id, self.wait)?),
                (None, _) => None,
            };
        }
        if next != now && next != self.next_leader_rx.as_ref().map(|l| l.id) {
            self.next_leader_rx = next
                .map(|id| LeaderPort::open(bus, id, self.wait))
                .transpose()?;
        }
        Ok(())
    }

    /// Publishes command `c` (and, in block mode, wakes the plant).
    pub fn send_command(&self, c: Command) -> anyhow::Result<()> {
        Ok(self.commands_out.send((), &[c])?)
    }

    /// Publishes this robot's share `s` (and, in block mode, wakes its followers).
    pub fn send_share(&self, s: Share) -> anyhow::Result<()> {
        Ok(self.shares_out.send(s)?)
    }

    /// The next frame of the run's plant: `(tick, t, flags, this robot's entry)`. Until
    /// `admitted` it repeats its hello every [`HELLO_EVERY`]. A signal (`stop`) ends the wait,
    /// and so does the plant's going away.
    pub fn next_frame(
        &self,
        robot: u32,
        admitted: bool,
        stop: &AtomicBool,
    ) -> Result<(u64, f64, u32, RobotMeasurement), End> {
        // Built only while not admitted: `process::id` is a system call, too dear per tick.
        let hello = (!admitted).then(|| Command {
            robot,
            kind: CommandKind::Hello.as_u32(),
            pid: std::process::id(),
            schema: SCHEMA_VERSION,
            ..Command::default()
        });
        let mut last_hello: Option<Instant> = None;
        self.frame_wait.wait(
            || -> Result<Option<_>, End> {
                if let Some(hello) =
                    hello.filter(|_| last_hello.is_none_or(|t| t.elapsed() >= HELLO_EVERY))
                {
                    self.send_command(hello)?;
                    last_hello = Some(Instant::now());
                }
                while let Some(s) = self.frame_rx.receive().map_err(port_error)? {
                    if self.plant.is_plant(robot, s.origin()) {
                        let f = s.user_header();
                        if f.flags & FRAME_STOP != 0 {
                            return Ok(Some((f.tick, f.t_s, f.flags, RobotMeasurement::default())));
                        }
                        let entries = s.payload();
                        let Some(entry) = entries.get(robot as usize) else {
                            return Err(End::Failed(anyhow!(
                                "robot id {robot} is above this simulation's limit: it holds robot ids 0 to {} (spawn --max-robots)",
                                entries.len().saturating_sub(1)
                            )));
                        };
                        return Ok(Some((f.tick, f.t_s, f.flags, *entry)));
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

    /// The leader's share of tick `k`. A signal (`stop`) or the plant's stop frame ends the
    /// wait.
    pub fn leader_share(&self, k: u64, stop: &AtomicBool) -> Result<Share, End> {
        let LeaderPort {
            id,
            rx,
            waiter,
            warned,
            ..
        } = self
            .leader_rx
            .as_ref()
            .ok_or_else(|| anyhow!("tick {k}: no leader to follow"))?;
        waiter.wait(
            || -> Result<Option<_>, End> {
                while let Some(s) = rx.receive().map_err(port_error)? {
                    let p = s.payload();
                    if p.robot != *id {
                        if !warned.replace(true) {
                            eprintln!(
                                "robot {}: ignored a share on robot {id}'s link that says it is robot {}'s",
                                self.robot, p.robot
                            );
                        }
                        continue;
                    }
                    if p.tick == k {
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
                    if stop && self.plant.is_plant(self.robot, s.origin()) {
                        return Err(End::Stopped);
                    }
                }
                Ok(())
            },
            |e| End::Failed(anyhow!("share listener failed: {e}")),
        )
    }
}

/// Runs `agent`'s robot until the plant stops the run. `leader` is the robot's leader at its
/// start: its share is subscribed to before the hello, so that the share of the robot's first
/// tick cannot be missed.
///
/// Fails with [`Refused`] when another process answers for the robot.
pub fn run_on_bus(
    names: &ServiceNames,
    mut agent: Agent,
    leader: Option<u32>,
    wait: WaitMode,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let robot = agent.robot();
    let bus = Bus::new(names.clone(), &names.agent_node(robot))?;
    let mut ports = Ports::open(&bus, robot, leader, wait)?;
    let pid = std::process::id();
    let mut admitted = false;
    let result = (|| -> Result<(), End> {
        loop {
            let (k, t, flags, entry) = ports.next_frame(robot, admitted, stop)?;
            if flags & FRAME_STOP != 0 {
                return Err(End::Stopped);
            }
            if entry.active == 0 {
                if admitted {
                    eprintln!("robot {robot}: left the simulation before tick {k}");
                    return Err(End::Stopped);
                }
                continue;
            }
            // A frame names who answers for each robot; an agent that is not the one is a stray
            // (a second `agent --robot ID` by hand) and must not act on its robot's behalf.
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
            admitted = true;
            ports.track_leader(&bus, &entry)?;
            let m = lockstep::RobotMeasurement::from_wire(robot, &entry);
            // Share own v, w, theta (and the reference sample relayed) first: the followers
            // need it for this same tick.
            ports.send_share(lockstep::wire::share_to_wire(k, robot, &agent.share(k, &m)))?;
            let leader_share = match Agent::leader(&m) {
                Some(_) => Some(lockstep::wire::share_from_wire(
                    &ports.leader_share(k, stop)?,
                )),
                None => None,
            };
            let command = agent
                .step(k, t, &m, leader_share)
                .map_err(|e| anyhow!("tick {k}: {e}"))?;
            ports.send_command(command.to_wire(pid))?;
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
