//! The one place that sizes, creates and opens every iceoryx2 service of a simulation.
//!
//! The orchestrator creates every service, sized for the run's [`Capacity`] (the creator fixes
//! the QoS, iceoryx2 0.10): up front, and each robot's share services before its agent starts;
//! the plant and the agents only open them. Each service
//! is created with the attribute `formation.schema`, which every opener requires.

use std::fmt::Debug;

use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::names::ServiceNames;
use crate::{
    Command, FrameHeader, GroupJoin, PlantControl, PlantEvent, PlantStatus, Reply, Request,
    RobotMeasurement, Share,
};
use crate::{MAX_ROBOTS, SCHEMA_VERSION};

/// A pub-sub service of payload `T` (a slice `[E]` for the frame and the commands) and user
/// header `H`.
pub type PubSub<T, H = ()> = publish_subscribe::PortFactory<ipc::Service, T, H>;
/// The measurement service: a [`FrameHeader`] and a slice of [`RobotMeasurement`]s.
pub type FrameService = PubSub<[RobotMeasurement], FrameHeader>;
/// The commands service: a slice of [`Command`]s per sample, one per robot of its agent.
pub type CommandService = PubSub<[Command]>;
/// An event service.
pub type Event = event::PortFactory<ipc::Service>;

/// How much one simulation holds, fixed when the orchestrator creates its services: robot ids
/// `0..robots` (the measurement frame's entries) and up to `agents` agent processes at once
/// (the ports and nodes of its services).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacity {
    /// Robot ids run from 0 to `robots - 1`; the frame has this many entries.
    pub robots: u32,
    /// Most agent processes at once.
    pub agents: u32,
}

impl Capacity {
    /// The capacity of a run that does not say: [`DEFAULT_ROBOTS`] robots, one process each.
    pub const DEFAULT: Capacity = Capacity::one_process_per_robot(DEFAULT_ROBOTS);

    /// `robots` robots, each its own agent process.
    pub const fn one_process_per_robot(robots: u32) -> Self {
        Self {
            robots,
            agents: robots,
        }
    }

    /// Processes that may open one service: every agent, the plant, the orchestrator and
    /// monitors ([`SYSTEM_NODES`]), up to [`MAX_TOOLS`] tools (`add-follower`, `remove`) and
    /// up to [`MAX_VIEWERS`] viewers.
    pub const fn nodes(self) -> usize {
        self.agents as usize + SYSTEM_NODES + MAX_TOOLS + MAX_VIEWERS
    }

    /// Whether `robot` is a robot id of this run.
    pub const fn holds(self, robot: u32) -> bool {
        robot < self.robots
    }

    /// Checks that the capacity is one a run may have: 1 to [`MAX_ROBOTS`] robots and 1 agent
    /// process or more, no more than robots.
    pub fn check(self) -> Result<Self, String> {
        if self.robots == 0 || self.robots as usize > MAX_ROBOTS {
            return Err(format!(
                "a simulation holds 1 to {MAX_ROBOTS} robots, not {}",
                self.robots
            ));
        }
        if self.agents == 0 || self.agents > self.robots {
            return Err(format!(
                "a simulation of {} robots has 1 to {} agent processes, not {}",
                self.robots, self.robots, self.agents
            ));
        }
        Ok(self)
    }
}

/// Robots a simulation holds unless it says otherwise (`spawn --max-robots`), at the least:
/// room for a run of a few robots to take joiners.
pub const DEFAULT_ROBOTS: u32 = 64;

/// Nodes of a simulation beside its agents, tools and viewers: the plant, the orchestrator,
/// a bridge or host daemon, and monitors.
pub const SYSTEM_NODES: usize = 8;

/// Viewers (`orchestrator view --sim`) the measurement service has room for beyond every
/// process a run needs: a viewer opens only that service, with one subscriber, so up to this
/// many never take a robot's or a tool's place (its `max_nodes` and `max_subscribers` count
/// them on top of the run's agents, the plant, the orchestrator and monitors).
pub const MAX_VIEWERS: usize = 4;

/// Most tools (`add-follower`, `remove`) one simulation serves at once: the publishers of
/// `requests` and the subscribers of `replies`. A tool holds its two ports from its request to
/// its reply (a few ms, or until the change it asked for is made at a tick boundary); one more
/// finds the services full and says so.
pub const MAX_TOOLS: usize = 32;

/// Attribute key holding [`SCHEMA_VERSION`].
pub const SCHEMA_KEY: &str = "formation.schema";

/// A failure on the bus, naming the service.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The node could not be created.
    #[error("cannot create the iceoryx2 node `{node}`: {reason}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service exists already (another orchestrator with this `--sim` name).
    #[error("service `{0}` exists already")]
    AlreadyExists(String),
    /// The service does not exist (no orchestrator with this `--sim` name is running).
    #[error("service `{0}` does not exist: is an orchestrator running this simulation (`--sim`)?")]
    DoesNotExist(String),
    /// As many processes as the service admits (`max_nodes`, sized by the run's
    /// [`Capacity`]) have it open.
    #[error("service `{0}` is open by as many processes as it admits (the run's capacity; `spawn --max-robots`)")]
    Full(String),
    /// The service was made by a binary with another message layout.
    #[error("service `{service}` speaks another bus schema than this binary (v{ours}): rebuild every binary of the workspace together")]
    SchemaMismatch {
        /// Service name.
        service: String,
        /// This binary's schema.
        ours: u32,
    },
    /// A port (publisher, subscriber, notifier, listener) or a sample could not be made or
    /// sent; iceoryx2's reason, as it states it.
    #[error("{0}")]
    Port(String),
    /// Any other iceoryx2 failure.
    #[error("{what} `{service}`: {reason}")]
    Other {
        /// What was attempted.
        what: &'static str,
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// A failure of an iceoryx2 port builder or sample, as a [`BusError::Port`]; for
/// `.map_err(port_error)` wherever a process makes its ports.
pub fn port_error(e: impl std::fmt::Debug) -> BusError {
    BusError::Port(reason(&e))
}

/// iceoryx2's reason for a failure, as it states it; and when this process has (almost) as
/// many files open as it may, which iceoryx2 reports only as `InternalFailure`, that too.
pub fn reason(e: &dyn Debug) -> String {
    let mut r = format!("{e:?}");
    if let Some((open, limit)) = open_files() {
        // What a failed attempt opened it closed again: close to the limit is at it.
        if open + 16 >= limit {
            r.push_str(&format!(
                " (this process has {open} files open and may have {limit}: too many open files; `ulimit -n`)"
            ));
        }
    }
    r
}

/// How many files this process has open, and its soft limit (`ulimit -n`), from `/proc`
/// (Linux); `None` where /proc cannot say.
pub fn open_files() -> Option<(usize, usize)> {
    let open = std::fs::read_dir("/proc/self/fd").ok()?.count();
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max open files"))?;
    let limit = line.split_whitespace().nth(3)?.parse().ok()?;
    Some((open, limit))
}

/// Creating or opening a service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Create it (the orchestrator), sized for a run of this capacity; fails if it exists.
    Create(Capacity),
    /// Open it (everyone else); fails if it does not exist.
    Open,
}

/// A process's node on the bus of one simulation.
pub struct Bus {
    /// The iceoryx2 node.
    pub node: Node<ipc::Service>,
    /// The simulation's names.
    pub names: ServiceNames,
}

/// A port limit of a service: a fixed number, or the run's [`Capacity::nodes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// This many.
    Fixed(usize),
    /// As many as the run has nodes.
    Nodes,
}

impl Limit {
    /// The number, for a run of capacity `capacity`.
    pub const fn of(self, capacity: Capacity) -> usize {
        match self {
            Limit::Fixed(n) => n,
            Limit::Nodes => capacity.nodes(),
        }
    }
}

/// Limits of a pub-sub service, as its creator (the orchestrator) fixes them. Every pub-sub
/// service also has `max_nodes` = [`Capacity::nodes`], [`MAX_BORROWED_SAMPLES`],
/// [`HISTORY_SIZE`] and [`SAFE_OVERFLOW`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Most publisher ports at once (`max_publishers`).
    pub publishers: Limit,
    /// Most subscriber ports at once (`max_subscribers`).
    pub subscribers: Limit,
    /// Samples a subscriber's queue holds per publisher (`subscriber_max_buffer_size`).
    pub buffer: usize,
}

impl Qos {
    /// Measurement frames, plant to agents. One publisher: the run's plant. A second plant
    /// started on a running simulation cannot publish (iceoryx2 refuses its publisher with
    /// `ExceedsMaxSupportedPublishers`), so it cannot stop or mislead the run's agents.
    pub const MEASUREMENTS: Qos = Qos {
        publishers: Limit::Fixed(1),
        subscribers: Limit::Nodes,
        buffer: 2,
    };
    /// [`Command`]s, agents to plant: a sample per agent process and tick.
    pub const COMMANDS: Qos = Qos {
        publishers: Limit::Nodes,
        subscribers: Limit::Fixed(2),
        buffer: 4,
    };
    /// [`Share`]s of one robot to its followers.
    pub const SHARE: Qos = Qos {
        publishers: Limit::Fixed(2),
        subscribers: Limit::Nodes,
        buffer: 2,
    };
    /// [`PlantControl`], orchestrator to plant.
    pub const CONTROL: Qos = Qos {
        publishers: Limit::Fixed(4),
        subscribers: Limit::Fixed(2),
        buffer: 16,
    };
    /// [`PlantEvent`]s, plant to orchestrator.
    pub const EVENTS: Qos = Qos {
        publishers: Limit::Fixed(2),
        subscribers: Limit::Fixed(4),
        buffer: 64,
    };
    /// [`Request`]s, tools to orchestrator: one publisher per tool.
    pub const REQUESTS: Qos = Qos {
        publishers: Limit::Fixed(MAX_TOOLS),
        subscribers: Limit::Fixed(2),
        buffer: 8,
    };
    /// [`Reply`]s, orchestrator to tools: one subscriber per tool. Every tool sees every reply,
    /// and the orchestrator may answer every tool in one go, so a tool's queue holds a reply per
    /// tool: with fewer, a burst of replies pushes the oldest, maybe its own, out of its queue.
    pub const REPLIES: Qos = Qos {
        publishers: Limit::Fixed(2),
        subscribers: Limit::Fixed(MAX_TOOLS),
        buffer: MAX_TOOLS,
    };
    /// [`GroupJoin`]s, orchestrator to the processes of groups: every group's process
    /// subscribes and takes the messages of its pid. Joins into groups are rare and each waits
    /// for its admission, so a few in a queue are plenty.
    pub const GROUP_JOINS: Qos = Qos {
        publishers: Limit::Fixed(2),
        subscribers: Limit::Nodes,
        buffer: 8,
    };
    /// [`PlantStatus`], plant to orchestrator.
    pub const STATUS: Qos = Qos {
        publishers: Limit::Fixed(2),
        subscribers: Limit::Fixed(8),
        buffer: 4,
    };
}

/// Samples one subscriber may hold at once (`subscriber_max_borrowed_samples`), on every pub-sub
/// service.
pub const MAX_BORROWED_SAMPLES: usize = 2;

/// Samples a new subscriber receives from before it connected (`history_size`): none, on every
/// pub-sub service.
pub const HISTORY_SIZE: usize = 0;

/// Whether a full subscriber queue drops its oldest sample to take a new one
/// (`enable_safe_overflow`), on every pub-sub service.
pub const SAFE_OVERFLOW: bool = true;

/// Most notifier and listener ports of an event service (`max_notifiers`, `max_listeners`; also
/// its `max_nodes`): the run's [`Capacity::nodes`].
pub const EVENT_PORTS: Limit = Limit::Nodes;

/// The value of the attribute [`SCHEMA_KEY`] on every pub-sub service: [`SCHEMA_VERSION`] in
/// decimal.
pub fn schema_value() -> String {
    SCHEMA_VERSION.to_string()
}

/// Creates (with the run's limits and the schema attribute) or opens (requiring it) the pub-sub
/// service that `$builder` builds: the same for a fixed payload and a slice, whose builders are
/// distinct types in iceoryx2.
macro_rules! create_or_open {
    ($builder:expr, $name:expr, $qos:expr, $access:expr) => {{
        let other = |what, e: &dyn Debug| BusError::Other {
            what,
            service: $name.to_string(),
            reason: reason(e),
        };
        match $access {
            Access::Create(capacity) => {
                let attrs = AttributeSpecifier::new()
                    .define(&Bus::schema_key(), &Bus::schema_value())
                    .map_err(|e| other("cannot define attributes of", &e))?;
                $builder
                    .max_publishers($qos.publishers.of(capacity))
                    .max_subscribers($qos.subscribers.of(capacity))
                    .max_nodes(capacity.nodes())
                    .subscriber_max_buffer_size($qos.buffer)
                    .subscriber_max_borrowed_samples(MAX_BORROWED_SAMPLES)
                    .history_size(HISTORY_SIZE)
                    .enable_safe_overflow(SAFE_OVERFLOW)
                    .create_with_attributes(&attrs)
                    .map_err(|e| match e {
                        PublishSubscribeCreateError::AlreadyExists => {
                            BusError::AlreadyExists($name.to_string())
                        }
                        e => other("cannot create service", &e),
                    })
            }
            Access::Open => {
                let verifier = AttributeVerifier::new()
                    .require(&Bus::schema_key(), &Bus::schema_value())
                    .map_err(|e| other("cannot require attributes of", &e))?;
                $builder
                    .open_with_attributes(&verifier)
                    .map_err(|e| match e {
                        PublishSubscribeOpenError::DoesNotExist => {
                            BusError::DoesNotExist($name.to_string())
                        }
                        PublishSubscribeOpenError::ExceedsMaxNumberOfNodes => {
                            BusError::Full($name.to_string())
                        }
                        PublishSubscribeOpenError::IncompatibleAttributes
                        | PublishSubscribeOpenError::IncompatibleTypes => {
                            BusError::SchemaMismatch {
                                service: $name.to_string(),
                                ours: SCHEMA_VERSION,
                            }
                        }
                        e => other("cannot open service", &e),
                    })
            }
        }
    }};
}

/// iceoryx2 logs at `Error` level unless `IOX2_LOG_LEVEL` says otherwise, from before the
/// first thing it does (loading its config warns).
fn quiet_logs() {
    static LOG_LEVEL: std::sync::Once = std::sync::Once::new();
    LOG_LEVEL.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

/// Marks every file descriptor above the standard streams close-on-exec: for a forked child
/// before it execs (`CommandExt::pre_exec`), so that the program it starts holds none of its
/// parent's bus files.
///
/// iceoryx2 opens its files (each service's static config, its node's files) without
/// `O_CLOEXEC`, so every program a process holding a bus starts inherits them, and they count
/// against the program's `ulimit -n`: the plant and every agent of a 2,000-robot run held the
/// orchestrator's 4,019 share service configs (two a robot of the run). Async-signal-safe in
/// practice (system calls only): one `close_range`, or where that is refused (kernels before
/// 5.11, some seccomp filters) one `fcntl` for each descriptor below the soft limit of open
/// files.
pub fn close_inherited_files_on_exec() -> std::io::Result<()> {
    // SAFETY: close_range with CLOSE_RANGE_CLOEXEC only sets flags of this process's
    // descriptors; it touches no memory.
    let done = unsafe {
        libc::syscall(
            libc::SYS_close_range,
            3 as libc::c_uint,
            libc::c_uint::MAX,
            libc::CLOSE_RANGE_CLOEXEC,
        )
    };
    if done == 0 {
        return Ok(());
    }
    // No close_range (before Linux 5.9), no CLOSE_RANGE_CLOEXEC (before 5.11), or a seccomp
    // filter that refuses it (EPERM in some container runtimes): one descriptor at a time.
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given; fcntl on any number is defined (EBADF
    // for one that is not open).
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        for fd in 3..limit.rlim_cur.min(1 << 20) as libc::c_int {
            let flags = libc::fcntl(fd, libc::F_GETFD);
            if flags >= 0 {
                libc::fcntl(fd, libc::F_SETFD, flags | libc::FD_CLOEXEC);
            }
        }
    }
    Ok(())
}

impl Bus {
    /// A node called `node_name` on simulation `names`, with iceoryx2's signal handling off:
    /// every process of the project handles SIGINT/SIGTERM itself.
    ///
    /// iceoryx2 logs at `Error` level unless `IOX2_LOG_LEVEL` says otherwise (its warning about
    /// the missing config file is noise here: every limit is set per service).
    pub fn new(names: ServiceNames, node_name: &str) -> Result<Self, BusError> {
        quiet_logs();
        Self::with_config(names, node_name, Config::global_config())
    }

    /// [`new`](Self::new) for one of many processes of a run (an agent process): its node
    /// leaves the cleanup of dead nodes to the orchestrator, which cleans up when one of its
    /// children dies. By default iceoryx2 looks for dead nodes among every node of the system
    /// when a node is created and dropped, and among a service's nodes when the service is
    /// opened: each agent's start then costs in proportion to the agents already running, and
    /// a start of N agents N² (1000 robots one process each: 530 agents up after 500 s).
    pub fn for_one_of_many(names: ServiceNames, node_name: &str) -> Result<Self, BusError> {
        quiet_logs();
        let mut config = Config::global_config().clone();
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
        Self::with_config(names, node_name, &config)
    }

    fn with_config(
        names: ServiceNames,
        node_name: &str,
        config: &Config,
    ) -> Result<Self, BusError> {
        let err = |reason: String| BusError::Node {
            node: node_name.to_string(),
            reason,
        };
        let name = NodeName::new(node_name).map_err(|e| err(reason(&e)))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| err(reason(&e)))?;
        Ok(Self { node, names })
    }

    fn service_name(name: &str) -> Result<ServiceName, BusError> {
        ServiceName::new(name).map_err(|e| BusError::Other {
            what: "invalid service name",
            service: name.to_string(),
            reason: reason(&e),
        })
    }

    fn schema_value() -> AttributeValue {
        schema_value()
            .as_str()
            .try_into()
            .expect("a number is a valid attribute value")
    }

    fn schema_key() -> AttributeKey {
        SCHEMA_KEY.try_into().expect("valid attribute key")
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        name: &str,
        qos: Qos,
        access: Access,
    ) -> Result<PubSub<T>, BusError> {
        let sn = Self::service_name(name)?;
        let builder = self.node.service_builder(&sn).publish_subscribe::<T>();
        create_or_open!(builder, name, qos, access)
    }

    fn pubsub_slice<E: Debug + ZeroCopySend + 'static, H: Debug + ZeroCopySend + 'static>(
        &self,
        name: &str,
        qos: Qos,
        access: Access,
    ) -> Result<PubSub<[E], H>, BusError> {
        let sn = Self::service_name(name)?;
        let builder = self
            .node
            .service_builder(&sn)
            .publish_subscribe::<[E]>()
            .user_header::<H>();
        create_or_open!(builder, name, qos, access)
    }

    fn event(&self, name: &str, access: Access) -> Result<Event, BusError> {
        let sn = Self::service_name(name)?;
        let builder = self.node.service_builder(&sn).event();
        let other = |what, e: &dyn Debug| BusError::Other {
            what,
            service: name.to_string(),
            reason: reason(e),
        };
        match access {
            Access::Create(capacity) => builder
                .max_notifiers(EVENT_PORTS.of(capacity))
                .max_listeners(EVENT_PORTS.of(capacity))
                .max_nodes(EVENT_PORTS.of(capacity))
                .create()
                .map_err(|e| match e {
                    EventCreateError::AlreadyExists => BusError::AlreadyExists(name.to_string()),
                    e => other("cannot create event service", &e),
                }),
            Access::Open => builder.open().map_err(|e| match e {
                EventOpenError::DoesNotExist => BusError::DoesNotExist(name.to_string()),
                e => other("cannot open event service", &e),
            }),
        }
    }

    /// Measurement frames, plant to agents.
    pub fn measurements(&self, access: Access) -> Result<FrameService, BusError> {
        self.pubsub_slice(&self.names.measurements(), Qos::MEASUREMENTS, access)
    }

    /// Wake-up of the agents after a frame.
    pub fn measurements_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.measurements(), access)
    }

    /// [`Command`]s, agents to plant.
    pub fn commands(&self, access: Access) -> Result<CommandService, BusError> {
        self.pubsub_slice(&self.names.commands(), Qos::COMMANDS, access)
    }

    /// Wake-up of the plant after a command.
    pub fn commands_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.commands(), access)
    }

    /// [`Share`]s of robot `id` to its followers.
    pub fn share(&self, id: u32, access: Access) -> Result<PubSub<Share>, BusError> {
        self.pubsub(&self.names.share(id), Qos::SHARE, access)
    }

    /// Wake-up of robot `id`'s followers after its share.
    pub fn share_event(&self, id: u32, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.share(id), access)
    }

    /// [`PlantControl`], orchestrator to plant.
    pub fn control(&self, access: Access) -> Result<PubSub<PlantControl>, BusError> {
        self.pubsub(&self.names.control(), Qos::CONTROL, access)
    }

    /// Wake-up of the plant after a control message.
    pub fn control_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.control(), access)
    }

    /// [`PlantEvent`]s, plant to orchestrator.
    pub fn events(&self, access: Access) -> Result<PubSub<PlantEvent>, BusError> {
        self.pubsub(&self.names.events(), Qos::EVENTS, access)
    }

    /// [`Request`]s, tools to orchestrator.
    pub fn requests(&self, access: Access) -> Result<PubSub<Request>, BusError> {
        self.pubsub(&self.names.requests(), Qos::REQUESTS, access)
    }

    /// [`Reply`]s, orchestrator to tools.
    pub fn replies(&self, access: Access) -> Result<PubSub<Reply>, BusError> {
        self.pubsub(&self.names.replies(), Qos::REPLIES, access)
    }

    /// [`GroupJoin`]s, orchestrator to the processes of groups.
    pub fn group_joins(&self, access: Access) -> Result<PubSub<GroupJoin>, BusError> {
        self.pubsub(&self.names.group_joins(), Qos::GROUP_JOINS, access)
    }

    /// [`PlantStatus`], plant to orchestrator.
    pub fn status(&self, access: Access) -> Result<PubSub<PlantStatus>, BusError> {
        self.pubsub(&self.names.status(), Qos::STATUS, access)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bus files of this process, as a program it starts sees them (`sh` listing its own
    /// descriptors).
    fn bus_files_of_a_child(close_first: bool) -> Vec<String> {
        use std::os::unix::process::CommandExt as _;
        let mut cmd = std::process::Command::new("sh");
        cmd.args(["-c", "ls -l /proc/$$/fd"]);
        if close_first {
            // SAFETY: close_inherited_files_on_exec is async-signal-safe.
            unsafe {
                cmd.pre_exec(close_inherited_files_on_exec);
            }
        }
        let out = cmd.output().expect("sh runs");
        assert!(out.status.success());
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| l.contains("iox2_"))
            .map(str::to_string)
            .collect()
    }

    /// A program started by a process that holds a bus inherits its iceoryx2 files, unless its
    /// child marked them close-on-exec first.
    #[test]
    fn a_started_program_holds_none_of_its_parents_bus_files() {
        let names = ServiceNames::new(&format!("inherit-test-{}", std::process::id()));
        let bus = Bus::new(names, "formation/inherit-test").unwrap();
        let _share = bus.share(7, Access::Create(Capacity::DEFAULT)).unwrap();
        let _event = bus
            .share_event(7, Access::Create(Capacity::DEFAULT))
            .unwrap();
        let inherited = bus_files_of_a_child(false);
        assert!(
            !inherited.is_empty(),
            "iceoryx2 opens its files close-on-exec now: close_inherited_files_on_exec is not needed"
        );
        assert_eq!(bus_files_of_a_child(true), Vec::<String>::new());
    }

    /// The files a process has open and its limit are read from /proc; a reason far from the
    /// limit is iceoryx2's alone.
    #[test]
    fn open_files_are_counted_against_the_limit() {
        let (open, limit) = open_files().expect("/proc of Linux");
        assert!(open >= 3 && open < limit, "{open} of {limit}");
        assert_eq!(reason(&"InternalFailure"), "\"InternalFailure\"");
    }

    /// A binary of another schema version opens nothing: the attribute check fails loudly.
    #[test]
    fn a_service_of_another_schema_is_refused_by_name() {
        let names = ServiceNames::new(&format!("schema-test-{}", std::process::id()));
        let bus = Bus::new(names.clone(), "formation/schema-test").unwrap();
        let attrs = AttributeSpecifier::new()
            .define(&Bus::schema_key(), &"0".try_into().unwrap())
            .unwrap();
        let _stale = bus
            .node
            .service_builder(&ServiceName::new(&names.commands()).unwrap())
            .publish_subscribe::<Command>()
            .max_publishers(8)
            .max_nodes(8)
            .create_with_attributes(&attrs)
            .unwrap();
        match bus.commands(Access::Open) {
            Err(BusError::SchemaMismatch { service, ours }) => {
                assert_eq!(service, names.commands());
                assert_eq!(ours, SCHEMA_VERSION);
            }
            Err(e) => panic!("wrong error: {e}"),
            Ok(_) => panic!("a service of schema v0 was opened"),
        }
        // And the services of this schema open.
        let create = Access::Create(Capacity::DEFAULT);
        let _ok = bus.control(create).unwrap();
        assert!(bus.control(Access::Open).is_ok());
        assert!(matches!(
            bus.control(create),
            Err(BusError::AlreadyExists(_))
        ));
        assert!(matches!(
            bus.status(Access::Open),
            Err(BusError::DoesNotExist(_))
        ));
    }

    /// What `crate::layout` (and so docs/protocol.md) says of each service is what iceoryx2
    /// records when the services are created: limits, payload type, user header, attributes, and
    /// which names also have an event service.
    #[test]
    fn the_services_are_created_as_the_layout_describes_them() {
        use crate::layout;
        let sim = format!("layout-test-{}", std::process::id());
        let names = ServiceNames::new(&sim);
        let bus = Bus::new(names.clone(), "formation/layout-test").unwrap();
        let robot = 3;
        let capacity = Capacity {
            robots: 100,
            agents: 10,
        };
        let key = Bus::schema_key();
        for s in layout::services() {
            let name = s
                .name
                .replace("{sim}", &sim)
                .replace("{id}", &robot.to_string());
            fn parts<
                T: Debug + iceoryx2::prelude::IceoryxSend + ?Sized,
                H: Debug + ZeroCopySend,
            >(
                f: PubSub<T, H>,
                event: Option<Event>,
            ) -> (
                iceoryx2::service::static_config::publish_subscribe::StaticConfig,
                iceoryx2::service::attribute::AttributeSet,
                Option<Event>,
            ) {
                (*f.static_config(), f.attributes().clone(), event)
            }
            let create = Access::Create(capacity);
            let (config, attributes, event) = match s.method {
                "measurements" => parts(
                    bus.measurements(create).unwrap(),
                    Some(bus.measurements_event(create).unwrap()),
                ),
                "commands" => parts(
                    bus.commands(create).unwrap(),
                    Some(bus.commands_event(create).unwrap()),
                ),
                "share" => parts(
                    bus.share(robot, create).unwrap(),
                    Some(bus.share_event(robot, create).unwrap()),
                ),
                "control" => parts(
                    bus.control(create).unwrap(),
                    Some(bus.control_event(create).unwrap()),
                ),
                "status" => parts(bus.status(create).unwrap(), None),
                "events" => parts(bus.events(create).unwrap(), None),
                "requests" => parts(bus.requests(create).unwrap(), None),
                "replies" => parts(bus.replies(create).unwrap(), None),
                "group_joins" => parts(bus.group_joins(create).unwrap(), None),
                other => panic!("layout names a service `{other}` that this test cannot create"),
            };
            let limits = (
                config.max_publishers(),
                config.max_subscribers(),
                config.subscriber_max_buffer_size(),
                config.subscriber_max_borrowed_samples(),
                config.history_size(),
                config.has_safe_overflow(),
                config.max_nodes(),
            );
            let want = (
                s.qos.publishers.of(capacity),
                s.qos.subscribers.of(capacity),
                s.qos.buffer,
                MAX_BORROWED_SAMPLES,
                HISTORY_SIZE,
                SAFE_OVERFLOW,
                capacity.nodes(),
            );
            assert_eq!(limits, want, "limits of {name}");
            let types = config.message_type_details();
            let payload = (
                types.payload.type_name().to_string(),
                types.payload.size(),
                types.payload.alignment(),
            );
            let p = &s.payload;
            assert_eq!(
                payload,
                (p.type_name.to_string(), p.size, p.align),
                "payload of {name}"
            );
            let header = &types.user_header;
            let want_header = match &s.header {
                Some(h) => (h.type_name.to_string(), h.size, h.align),
                None => ("()".to_string(), 0, 1),
            };
            assert_eq!(
                (
                    header.type_name().to_string(),
                    header.size(),
                    header.alignment()
                ),
                want_header,
                "user header of {name}"
            );
            assert_eq!(
                types.payload.variant()
                    == iceoryx2::service::static_config::message_type_details::TypeVariant::Dynamic,
                s.slice,
                "slice payload of {name}"
            );
            assert_eq!(attributes.number_of_attributes(), 1, "attributes of {name}");
            assert_eq!(
                attributes.key_value(&key, 0).map(|v| v.to_string()),
                Some(schema_value()),
                "schema attribute of {name}"
            );
            assert_eq!(name, pubsub_name(&names, s.method, robot));
            assert_eq!(event.is_some(), s.event, "event service of {name}");
            if let Some(e) = event {
                let c = e.static_config();
                let limits = (c.max_notifiers(), c.max_listeners(), c.max_nodes());
                let ports = EVENT_PORTS.of(capacity);
                assert_eq!(limits, (ports, ports, ports), "event {name}");
                assert_eq!(e.attributes().number_of_attributes(), 0, "event {name}");
                assert_eq!(e.name().as_str(), name, "event {name}");
            }
        }
    }

    fn pubsub_name(names: &ServiceNames, method: &str, robot: u32) -> String {
        match method {
            "measurements" => names.measurements(),
            "commands" => names.commands(),
            "share" => names.share(robot),
            "control" => names.control(),
            "status" => names.status(),
            "events" => names.events(),
            "requests" => names.requests(),
            "replies" => names.replies(),
            "group_joins" => names.group_joins(),
            other => panic!("no service method `{other}`"),
        }
    }
}
