//! The one place that sizes, creates and opens every iceoryx2 service of a simulation.
//!
//! The orchestrator creates every service up front, sized for [`MAX_ROBOTS`] (the creator fixes
//! the QoS, iceoryx2 0.10); the plant and the agents only open them. Each service is created with
//! the attribute `formation.schema`, which every opener requires.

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
    Command, MeasurementFrame, PlantControl, PlantEvent, PlantStatus, Reply, Request, Share,
};
use crate::{MAX_ROBOTS, SCHEMA_VERSION};

/// A pub-sub service of payload `T`.
pub type PubSub<T> = publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// An event service.
pub type Event = event::PortFactory<ipc::Service>;

/// Processes that may open one service: every agent, the plant, the orchestrator, a few
/// short-lived tools (`add-follower`, `remove`, monitors), and up to [`MAX_VIEWERS`] viewers
/// on top. The services of the tools, `requests` and `replies`, are opened by the orchestrator
/// and at most [`MAX_TOOLS`] tools.
pub const MAX_NODES: usize = MAX_ROBOTS + 8 + MAX_VIEWERS;

/// Viewers (`orchestrator view --sim`) the measurement service has room for beyond every
/// process a run needs: a viewer opens only that service, with one subscriber, so up to this
/// many never take a robot's or a tool's place (its `max_nodes` and `max_subscribers` count
/// them on top of [`MAX_ROBOTS`] agents, the plant, the orchestrator and monitors).
pub const MAX_VIEWERS: usize = 4;

/// Most tools (`add-follower`, `remove`) one simulation serves at once: the publishers of
/// `requests` and the subscribers of `replies`. A tool holds its two ports from its request to
/// its reply (a few ms, or until the change it asked for is made at a tick boundary); one more
/// finds the services full and says so.
pub const MAX_TOOLS: usize = 32;

// The orchestrator and every tool fit on the tools' services.
const _: () = assert!(MAX_TOOLS < MAX_NODES);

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
    /// As many processes as the service admits (`max_nodes`) have it open.
    #[error("service `{service}` is open by as many processes as it admits ({max})")]
    Full {
        /// Service name.
        service: String,
        /// Its `max_nodes`.
        max: usize,
    },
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
    BusError::Port(format!("{e:?}"))
}

/// Creating or opening a service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Create it (the orchestrator); fails if it exists.
    Create,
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

/// Limits of a pub-sub service, as its creator (the orchestrator) fixes them. Every pub-sub
/// service also has `max_nodes` = [`MAX_NODES`], [`MAX_BORROWED_SAMPLES`], [`HISTORY_SIZE`] and
/// [`SAFE_OVERFLOW`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Most publisher ports at once (`max_publishers`).
    pub publishers: usize,
    /// Most subscriber ports at once (`max_subscribers`).
    pub subscribers: usize,
    /// Samples a subscriber's queue holds per publisher (`subscriber_max_buffer_size`).
    pub buffer: usize,
}

impl Qos {
    /// [`MeasurementFrame`]s, plant to agents. One publisher: the run's plant. A second plant
    /// started on a running simulation cannot publish (iceoryx2 refuses its publisher with
    /// `ExceedsMaxSupportedPublishers`), so it cannot stop or mislead the run's agents.
    pub const MEASUREMENTS: Qos = Qos {
        publishers: 1,
        subscribers: MAX_NODES,
        buffer: 2,
    };
    /// [`Command`]s, agents to plant.
    pub const COMMANDS: Qos = Qos {
        publishers: MAX_NODES,
        subscribers: 2,
        buffer: 4,
    };
    /// [`Share`]s of one robot to its followers.
    pub const SHARE: Qos = Qos {
        publishers: 2,
        subscribers: MAX_NODES,
        buffer: 2,
    };
    /// [`PlantControl`], orchestrator to plant.
    pub const CONTROL: Qos = Qos {
        publishers: 4,
        subscribers: 2,
        buffer: 16,
    };
    /// [`PlantEvent`]s, plant to orchestrator.
    pub const EVENTS: Qos = Qos {
        publishers: 2,
        subscribers: 4,
        buffer: 64,
    };
    /// [`Request`]s, tools to orchestrator: one publisher per tool.
    pub const REQUESTS: Qos = Qos {
        publishers: MAX_TOOLS,
        subscribers: 2,
        buffer: 8,
    };
    /// [`Reply`]s, orchestrator to tools: one subscriber per tool. Every tool sees every reply,
    /// and the orchestrator may answer every tool in one go, so a tool's queue holds a reply per
    /// tool: with fewer, a burst of replies pushes the oldest, maybe its own, out of its queue.
    pub const REPLIES: Qos = Qos {
        publishers: 2,
        subscribers: MAX_TOOLS,
        buffer: MAX_TOOLS,
    };
    /// [`PlantStatus`], plant to orchestrator.
    pub const STATUS: Qos = Qos {
        publishers: 2,
        subscribers: 8,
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
/// its `max_nodes`).
pub const EVENT_PORTS: usize = MAX_NODES;

/// The value of the attribute [`SCHEMA_KEY`] on every pub-sub service: [`SCHEMA_VERSION`] in
/// decimal.
pub fn schema_value() -> String {
    SCHEMA_VERSION.to_string()
}

impl Bus {
    /// A node called `node_name` on simulation `names`, with iceoryx2's signal handling off:
    /// every process of the project handles SIGINT/SIGTERM itself.
    ///
    /// iceoryx2 logs at `Error` level unless `IOX2_LOG_LEVEL` says otherwise (its warning about
    /// the missing config file is noise here: every limit is set per service).
    pub fn new(names: ServiceNames, node_name: &str) -> Result<Self, BusError> {
        static LOG_LEVEL: std::sync::Once = std::sync::Once::new();
        LOG_LEVEL.call_once(|| set_log_level_from_env_or(LogLevel::Error));
        let err = |reason: String| BusError::Node {
            node: node_name.to_string(),
            reason,
        };
        let name = NodeName::new(node_name).map_err(|e| err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| err(format!("{e:?}")))?;
        Ok(Self { node, names })
    }

    fn service_name(name: &str) -> Result<ServiceName, BusError> {
        ServiceName::new(name).map_err(|e| BusError::Other {
            what: "invalid service name",
            service: name.to_string(),
            reason: format!("{e:?}"),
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
        let other = |what, e: &dyn Debug| BusError::Other {
            what,
            service: name.to_string(),
            reason: format!("{e:?}"),
        };
        match access {
            Access::Create => {
                let attrs = AttributeSpecifier::new()
                    .define(&Self::schema_key(), &Self::schema_value())
                    .map_err(|e| other("cannot define attributes of", &e))?;
                builder
                    .max_publishers(qos.publishers)
                    .max_subscribers(qos.subscribers)
                    .max_nodes(MAX_NODES)
                    .subscriber_max_buffer_size(qos.buffer)
                    .subscriber_max_borrowed_samples(MAX_BORROWED_SAMPLES)
                    .history_size(HISTORY_SIZE)
                    .enable_safe_overflow(SAFE_OVERFLOW)
                    .create_with_attributes(&attrs)
                    .map_err(|e| match e {
                        PublishSubscribeCreateError::AlreadyExists => {
                            BusError::AlreadyExists(name.to_string())
                        }
                        e => other("cannot create service", &e),
                    })
            }
            Access::Open => {
                let verifier = AttributeVerifier::new()
                    .require(&Self::schema_key(), &Self::schema_value())
                    .map_err(|e| other("cannot require attributes of", &e))?;
                builder
                    .open_with_attributes(&verifier)
                    .map_err(|e| match e {
                        PublishSubscribeOpenError::DoesNotExist => {
                            BusError::DoesNotExist(name.to_string())
                        }
                        PublishSubscribeOpenError::ExceedsMaxNumberOfNodes => BusError::Full {
                            service: name.to_string(),
                            max: MAX_NODES,
                        },
                        PublishSubscribeOpenError::IncompatibleAttributes
                        | PublishSubscribeOpenError::IncompatibleTypes => {
                            BusError::SchemaMismatch {
                                service: name.to_string(),
                                ours: SCHEMA_VERSION,
                            }
                        }
                        e => other("cannot open service", &e),
                    })
            }
        }
    }

    fn event(&self, name: &str, access: Access) -> Result<Event, BusError> {
        let sn = Self::service_name(name)?;
        let builder = self.node.service_builder(&sn).event();
        let other = |what, e: &dyn Debug| BusError::Other {
            what,
            service: name.to_string(),
            reason: format!("{e:?}"),
        };
        match access {
            Access::Create => builder
                .max_notifiers(EVENT_PORTS)
                .max_listeners(EVENT_PORTS)
                .max_nodes(EVENT_PORTS)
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

    /// [`MeasurementFrame`]s, plant to agents.
    pub fn measurements(&self, access: Access) -> Result<PubSub<MeasurementFrame>, BusError> {
        self.pubsub(&self.names.measurements(), Qos::MEASUREMENTS, access)
    }

    /// Wake-up of the agents after a frame.
    pub fn measurements_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.measurements(), access)
    }

    /// [`Command`]s, agents to plant.
    pub fn commands(&self, access: Access) -> Result<PubSub<Command>, BusError> {
        self.pubsub(&self.names.commands(), Qos::COMMANDS, access)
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

    /// [`PlantStatus`], plant to orchestrator.
    pub fn status(&self, access: Access) -> Result<PubSub<PlantStatus>, BusError> {
        self.pubsub(&self.names.status(), Qos::STATUS, access)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            .max_publishers(MAX_NODES)
            .max_nodes(MAX_NODES)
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
        let _ok = bus.control(Access::Create).unwrap();
        assert!(bus.control(Access::Open).is_ok());
        assert!(matches!(
            bus.control(Access::Create),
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
        let key = Bus::schema_key();
        for s in layout::services() {
            let name = s
                .name
                .replace("{sim}", &sim)
                .replace("{id}", &robot.to_string());
            fn parts<T: Debug + ZeroCopySend>(
                f: PubSub<T>,
                event: Option<Event>,
            ) -> (
                iceoryx2::service::static_config::publish_subscribe::StaticConfig,
                iceoryx2::service::attribute::AttributeSet,
                Option<Event>,
            ) {
                (*f.static_config(), f.attributes().clone(), event)
            }
            let create = Access::Create;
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
                s.qos.publishers,
                s.qos.subscribers,
                s.qos.buffer,
                MAX_BORROWED_SAMPLES,
                HISTORY_SIZE,
                SAFE_OVERFLOW,
                MAX_NODES,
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
            assert_eq!(
                (
                    header.type_name().to_string(),
                    header.size(),
                    header.alignment()
                ),
                ("()".to_string(), 0, 1),
                "user header of {name}"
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
                assert_eq!(
                    limits,
                    (EVENT_PORTS, EVENT_PORTS, EVENT_PORTS),
                    "event {name}"
                );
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
            other => panic!("no service method `{other}`"),
        }
    }
}
