//! The orchestrator's side of the bus: it creates every service of a simulation up front, sized
//! for the run, and owns them until every child is gone; each robot's share services it creates
//! before the robot's agent starts and holds until that agent does.

use bus_types::codes::{ControlKind, Phase};
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::{Bus, BusError, Capacity, PlantControl, PlantStatus, ServiceNames, Share};
use bus_types::{GroupJoin, PlantEvent, Reply, Request};
use iceoryx2::node::NodeView as _;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::open_files::{BESIDE as SPARE_FILES, ORCHESTRATOR_PER_ROBOT};

/// Why the services could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SimBusError {
    /// Another orchestrator runs this simulation name.
    #[error("a simulation named `{sim}` is already running{}; pick another name with --sim", pid.map(|p| format!(" (orchestrator pid {p})")).unwrap_or_default())]
    InUse {
        /// The `--sim` name.
        sim: String,
        /// The other orchestrator's pid, if known.
        pid: Option<u32>,
    },
    /// Any other bus failure.
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// The static services, kept open for the whole run.
type StaticServices = (
    FrameService,
    CommandService,
    PubSub<PlantControl>,
    PubSub<PlantStatus>,
    (PubSub<PlantEvent>, PubSub<Request>, PubSub<Reply>),
    PubSub<GroupJoin>,
    Vec<Event>,
);

/// Every service of one simulation, and the orchestrator's ports on them.
pub struct SimBus {
    /// The orchestrator's node.
    pub bus: Bus,
    /// What the services hold.
    pub capacity: Capacity,
    _services: StaticServices,
    shares: Vec<(u32, PubSub<Share>, Event)>,
    /// Robots whose share services the orchestrator holds for the whole run: robots started by
    /// hand (a user may start one again), and reused ids whose old services were opened (their
    /// old agent's ports on them say nothing of the new one's).
    kept: std::collections::HashSet<u32>,
    control_tx: Publisher<ipc::Service, PlantControl, ()>,
    control_wake: Notifier<ipc::Service>,
    status_rx: Subscriber<ipc::Service, PlantStatus, ()>,
    event_rx: Subscriber<ipc::Service, PlantEvent, ()>,
    request_rx: Subscriber<ipc::Service, Request, ()>,
    reply_tx: Publisher<ipc::Service, Reply, ()>,
    group_join_tx: Publisher<ipc::Service, GroupJoin, ()>,
}

fn other(what: &'static str, service: String, e: impl std::fmt::Debug) -> BusError {
    BusError::Other {
        what,
        service,
        reason: format!("{e:?}"),
    }
}

impl SimBus {
    /// Creates the services of simulation `names`, sized for `capacity`, with a share service
    /// for each of `robots`.
    ///
    /// Creating the node first removes what dead processes of an earlier run left behind
    /// (iceoryx2 cleans up dead nodes when a node is created).
    pub fn create(
        names: &ServiceNames,
        capacity: Capacity,
        robots: &[u32],
    ) -> Result<Self, SimBusError> {
        let create = Access::Create(capacity);
        let bus = Bus::new(names.clone(), &names.orchestrator_node())?;
        let in_use = |pid| SimBusError::InUse {
            sim: names.sim().to_string(),
            pid,
        };
        if let Some(pid) = other_orchestrator(&bus, names) {
            return Err(in_use(Some(pid)));
        }
        let map = |e: BusError| match e {
            BusError::AlreadyExists(_) => in_use(None),
            e => SimBusError::Bus(e),
        };
        let measurements = bus.measurements(create).map_err(map)?;
        let measurements_event = bus.measurements_event(create).map_err(map)?;
        let commands = bus.commands(create).map_err(map)?;
        let commands_event = bus.commands_event(create).map_err(map)?;
        let control = bus.control(create).map_err(map)?;
        let control_event = bus.control_event(create).map_err(map)?;
        let status = bus.status(create).map_err(map)?;
        let events = bus.events(create).map_err(map)?;
        // Replies first, and the requests' subscriber right after its service: a tool opens
        // both services and then sends; `add-follower` also resends a request no subscriber took.
        let replies = bus.replies(create).map_err(map)?;
        let reply_tx = replies
            .publisher_builder()
            .create()
            .map_err(|e| other("cannot create a publisher on", names.replies(), e))?;
        let requests = bus.requests(create).map_err(map)?;
        let request_rx = requests
            .subscriber_builder()
            .create()
            .map_err(|e| other("cannot create a subscriber on", names.requests(), e))?;
        let event_rx = events
            .subscriber_builder()
            .create()
            .map_err(|e| other("cannot create a subscriber on", names.events(), e))?;
        let control_tx = control
            .publisher_builder()
            .create()
            .map_err(|e| other("cannot create a publisher on", names.control(), e))?;
        let control_wake = control_event
            .notifier_builder()
            .create()
            .map_err(|e| other("cannot create a notifier on", names.control(), e))?;
        // Before any agent starts: a group's process subscribes when it opens its ports.
        let group_joins = bus.group_joins(create).map_err(map)?;
        let group_join_tx = group_joins
            .publisher_builder()
            .create()
            .map_err(|e| other("cannot create a publisher on", names.group_joins(), e))?;
        let status_rx = status
            .subscriber_builder()
            .create()
            .map_err(|e| other("cannot create a subscriber on", names.status(), e))?;
        let mut me = Self {
            bus,
            capacity,
            _services: (
                measurements,
                commands,
                control,
                status,
                (events, requests, replies),
                group_joins,
                vec![measurements_event, commands_event, control_event],
            ),
            shares: Vec::new(),
            kept: Default::default(),
            control_tx,
            control_wake,
            status_rx,
            event_rx,
            request_rx,
            group_join_tx,
            reply_tx,
        };
        for &id in robots {
            me.add_share(id).map_err(map)?;
        }
        Ok(me)
    }

    /// Creates robot `id`'s share services (before its agent starts).
    ///
    /// A reused id's services may outlive [`remove_share`](Self::remove_share) a little: a
    /// killed agent's node holds them until its dead node is cleaned up (done here), a follower
    /// of the robot until it has moved to its new leader. They are then opened instead: they
    /// are the same services (name, payload, limits, schema).
    pub fn add_share(&mut self, id: u32) -> Result<(), BusError> {
        let access = Access::Create(self.capacity);
        let create = |bus: &Bus| -> Result<(PubSub<Share>, Event), BusError> {
            Ok((bus.share(id, access)?, bus.share_event(id, access)?))
        };
        let (s, e) = match create(&self.bus) {
            Err(BusError::AlreadyExists(_)) => {
                self.cleanup_dead();
                match create(&self.bus) {
                    Err(BusError::AlreadyExists(_)) => {
                        self.kept.insert(id);
                        (
                            self.bus.share(id, Access::Open)?,
                            self.bus.share_event(id, Access::Open)?,
                        )
                    }
                    other => other?,
                }
            }
            other => other?,
        };
        self.shares.push((id, s, e));
        Ok(())
    }

    /// Holds robot `id`'s share services for the whole run (a robot started by hand).
    pub fn keep_share(&mut self, id: u32) {
        self.kept.insert(id);
    }

    /// Drops the orchestrator's handles of the share services that their robots' processes hold
    /// now (a publisher and a notifier, made when the agent opened its ports, before its hello),
    /// but for the [kept](Self::keep_share) ones, and returns how many it holds that it may
    /// still drop. iceoryx2 keeps a service while any process holds it: the shares live on with
    /// their agents and followers, and the orchestrator holds files only for robots whose
    /// agents are still starting (4 a robot: all of a 10,000-robot run would be twice this
    /// machine's limit of 20,000).
    pub fn release_held_shares(&mut self) -> usize {
        if self.shares.len() > self.kept.len() {
            let kept = &self.kept;
            self.shares.retain(|(id, share, event)| {
                kept.contains(id)
                    || share.dynamic_config().number_of_publishers() == 0
                    || event.dynamic_config().number_of_notifiers() == 0
            });
        }
        self.shares
            .iter()
            .filter(|(id, _, _)| !self.kept.contains(id))
            .count()
    }

    /// [`add_share`](Self::add_share) for each of `robots`, once the orchestrator's open files
    /// leave room for them: until then it waits for the agents started before to take their
    /// shares ([`release_held_shares`](Self::release_held_shares)), while `go_on()` (false: an
    /// interrupt, or a process of the run gone; then it makes nothing and returns `false`), at
    /// most `limit` (then it fails, saying so).
    pub fn add_shares_with_room(
        &mut self,
        robots: &[u32],
        limit: std::time::Duration,
        mut go_on: impl FnMut() -> bool,
    ) -> Result<bool, BusError> {
        let need = ORCHESTRATOR_PER_ROBOT as usize * robots.len() + SPARE_FILES as usize;
        let start = std::time::Instant::now();
        loop {
            let pending = self.release_held_shares();
            // Nothing to wait for, or room enough (read from /proc only when something is held).
            if pending == 0
                || bus_types::services::open_files()
                    .is_none_or(|(open, files)| open + need <= files)
            {
                break;
            }
            if !go_on() {
                return Ok(false);
            }
            if start.elapsed() > limit {
                return Err(BusError::Other {
                    what: "no room in the orchestrator's open files for",
                    service: self.bus.names.share(robots.first().copied().unwrap_or_default()),
                    reason: format!(
                        "the agents of {pending} robots started before have not taken their shares within {limit:?}"
                    ),
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        robots.iter().try_for_each(|&id| self.add_share(id))?;
        Ok(true)
    }

    /// Drops robot `id`'s share services (its agent is gone): iceoryx2 removes them with their
    /// last holder.
    pub fn remove_share(&mut self, id: u32) {
        self.shares.retain(|(s, _, _)| *s != id);
        self.kept.remove(&id);
    }

    /// Sends a control message of `kind` with argument `tick` to the plant.
    pub fn send_control(&self, kind: ControlKind, tick: u64) -> Result<(), BusError> {
        self.send(PlantControl {
            kind: kind.as_u32(),
            tick,
            ..PlantControl::default()
        })
    }

    /// Sends a control message to the plant.
    pub fn send(&self, msg: PlantControl) -> Result<(), BusError> {
        let name = || self.bus.names.control();
        self.control_tx
            .send_copy(msg)
            .map_err(|e| other("cannot send on", name(), e))?;
        self.control_wake
            .notify()
            .map_err(|e| other("cannot notify on", name(), e))?;
        Ok(())
    }

    /// Asks the plant to stop at the next tick boundary.
    pub fn request_stop(&self) -> Result<(), BusError> {
        self.send_control(ControlKind::Stop, 0)
    }

    /// The newest status the plant has published since the last call, if any.
    pub fn latest_status(&self) -> Option<PlantStatus> {
        let mut latest = None;
        while let Ok(Some(s)) = self.status_rx.receive() {
            latest = Some(*s.payload());
        }
        latest
    }

    /// The plant's first status, once it has published one: waits while `running` says the
    /// plant runs, for at most `limit`. Reading it connects this process to the plant's status
    /// and event ports; a port created and gone between two reads is never read, so a plant that ends
    /// before the orchestrator first looks (a numerical fault at tick 0 on a loaded machine)
    /// would take its last word with it.
    pub fn first_status(
        &self,
        limit: std::time::Duration,
        mut running: impl FnMut() -> bool,
    ) -> Option<PlantStatus> {
        let until = std::time::Instant::now() + limit;
        loop {
            if let Some(s) = self.latest_status() {
                // The plant's event port exists by now too: looking connects it, and takes
                // nothing.
                let _ = self.event_rx.has_samples();
                return Some(s);
            }
            if !running() || std::time::Instant::now() >= until {
                // What it published on its way out is still there to be read.
                return self.latest_status();
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    /// The plant's last word after it exited: receives until a status of a final phase
    /// arrives, for at most `limit`. A receive can fail while the exited plant's ports are
    /// torn down; it is retried instead of taken as "nothing more".
    pub fn final_status(&self, limit: std::time::Duration) -> Option<PlantStatus> {
        let until = std::time::Instant::now() + limit;
        let mut latest = None;
        loop {
            match self.status_rx.receive() {
                Ok(Some(s)) => {
                    let s = *s.payload();
                    latest = Some(s);
                    if Phase::try_from(s.phase).is_ok_and(Phase::is_over) {
                        return latest;
                    }
                }
                Ok(None) | Err(_) if std::time::Instant::now() >= until => return latest,
                Ok(None) | Err(_) => std::thread::sleep(std::time::Duration::from_millis(2)),
            }
        }
    }

    /// The plant's membership events since the last call.
    pub fn events(&self) -> Vec<PlantEvent> {
        let mut out = Vec::new();
        while let Ok(Some(s)) = self.event_rx.receive() {
            out.push(*s.payload());
        }
        out
    }

    /// The tools' requests since the last call.
    pub fn requests(&self) -> Vec<Request> {
        let mut out = Vec::new();
        while let Ok(Some(s)) = self.request_rx.receive() {
            out.push(*s.payload());
        }
        out
    }

    /// Answers a tool.
    pub fn reply(&self, reply: Reply) {
        // A tool that gave up waiting is no reason to stop the run.
        let _ = self.reply_tx.send_copy(reply);
    }

    /// Hands joiner `join.robot` to the group's process `join.pid` (`add-follower --into-group`).
    pub fn send_group_join(&self, join: GroupJoin) -> Result<(), BusError> {
        self.group_join_tx
            .send_copy(join)
            .map(|_| ())
            .map_err(|e| other("cannot send on", self.bus.names.group_joins(), e))
    }

    /// Removes what dead processes (a killed child) left on the bus.
    pub fn cleanup_dead(&self) {
        let _ = self.bus.node.try_cleanup_dead_nodes();
    }
}

/// The pid of another living orchestrator node of this simulation, if any.
fn other_orchestrator(bus: &Bus, names: &ServiceNames) -> Option<u32> {
    let me = bus.node.id().value();
    let want = names.orchestrator_node();
    let mut found = None;
    let _ = Node::<ipc::Service>::list(bus.node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if view.id().value() != me {
                if let Some(d) = view.details() {
                    if d.name().as_str() == want {
                        found = Some(d.process_id().value() as u32);
                        return CallbackProgression::Stop;
                    }
                }
            }
        }
        CallbackProgression::Continue
    });
    found
}
