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

use crate::messages::{
    Command, MeasurementFrame, PlantControl, PlantEvent, PlantStatus, Reply, Request, Share,
};
use crate::names::ServiceNames;
use crate::{MAX_ROBOTS, SCHEMA_VERSION};

/// A pub-sub service of payload `T`.
pub type PubSub<T> = publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// An event service.
pub type Event = event::PortFactory<ipc::Service>;

/// Processes that may open one service: every agent, the plant, the orchestrator, and a few
/// short-lived tools (`add-follower`, `remove`, monitors).
pub const MAX_NODES: usize = MAX_ROBOTS + 8;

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
    /// The service was made by a binary with another message layout.
    #[error("service `{service}` speaks another bus schema than this binary (v{ours}): rebuild every binary of the workspace together")]
    SchemaMismatch {
        /// Service name.
        service: String,
        /// This binary's schema.
        ours: u32,
    },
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

/// Limits of a pub-sub service.
#[derive(Debug, Clone, Copy)]
struct Qos {
    publishers: usize,
    subscribers: usize,
    buffer: usize,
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
        SCHEMA_VERSION
            .to_string()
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
                    .subscriber_max_borrowed_samples(2)
                    .history_size(0)
                    .enable_safe_overflow(true)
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
                .max_notifiers(MAX_NODES)
                .max_listeners(MAX_NODES)
                .max_nodes(MAX_NODES)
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
        let qos = Qos {
            publishers: 2,
            subscribers: MAX_NODES,
            buffer: 2,
        };
        self.pubsub(&self.names.measurements(), qos, access)
    }

    /// Wake-up of the agents after a frame.
    pub fn measurements_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.measurements(), access)
    }

    /// [`Command`]s, agents to plant.
    pub fn commands(&self, access: Access) -> Result<PubSub<Command>, BusError> {
        let qos = Qos {
            publishers: MAX_NODES,
            subscribers: 2,
            buffer: 4,
        };
        self.pubsub(&self.names.commands(), qos, access)
    }

    /// Wake-up of the plant after a command.
    pub fn commands_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.commands(), access)
    }

    /// [`Share`]s of robot `id` to its followers.
    pub fn share(&self, id: u32, access: Access) -> Result<PubSub<Share>, BusError> {
        let qos = Qos {
            publishers: 2,
            subscribers: MAX_NODES,
            buffer: 2,
        };
        self.pubsub(&self.names.share(id), qos, access)
    }

    /// Wake-up of robot `id`'s followers after its share.
    pub fn share_event(&self, id: u32, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.share(id), access)
    }

    /// [`PlantControl`], orchestrator to plant.
    pub fn control(&self, access: Access) -> Result<PubSub<PlantControl>, BusError> {
        let qos = Qos {
            publishers: 4,
            subscribers: 2,
            buffer: 16,
        };
        self.pubsub(&self.names.control(), qos, access)
    }

    /// Wake-up of the plant after a control message.
    pub fn control_event(&self, access: Access) -> Result<Event, BusError> {
        self.event(&self.names.control(), access)
    }

    /// [`PlantEvent`]s, plant to orchestrator.
    pub fn events(&self, access: Access) -> Result<PubSub<PlantEvent>, BusError> {
        let qos = Qos {
            publishers: 2,
            subscribers: 4,
            buffer: 64,
        };
        self.pubsub(&self.names.events(), qos, access)
    }

    /// [`Request`]s, tools to orchestrator.
    pub fn requests(&self, access: Access) -> Result<PubSub<Request>, BusError> {
        let qos = Qos {
            publishers: 8,
            subscribers: 2,
            buffer: 8,
        };
        self.pubsub(&self.names.requests(), qos, access)
    }

    /// [`Reply`]s, orchestrator to tools.
    pub fn replies(&self, access: Access) -> Result<PubSub<Reply>, BusError> {
        let qos = Qos {
            publishers: 2,
            subscribers: 8,
            buffer: 8,
        };
        self.pubsub(&self.names.replies(), qos, access)
    }

    /// [`PlantStatus`], plant to orchestrator.
    pub fn status(&self, access: Access) -> Result<PubSub<PlantStatus>, BusError> {
        let qos = Qos {
            publishers: 2,
            subscribers: 8,
            buffer: 4,
        };
        self.pubsub(&self.names.status(), qos, access)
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
}
