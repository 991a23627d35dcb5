//! Every message that crosses a process boundary of the formation co-simulation, the service
//! names, and the one place that sizes and opens each iceoryx2 service.
//!
//! All payloads are `#[repr(C)]`, fixed size, plain `f64`/`u64`/`u32`, with the tick in each and
//! explicit padding; their sizes and alignments are pinned at compile time. Every service carries
//! the attribute `formation.schema = SCHEMA_VERSION`, which openers require, so a binary built
//! from another layout fails loudly at start instead of misreading bytes.
#![warn(missing_docs)]

pub mod bench;
pub mod bridge;
pub mod codes;
pub mod convert;
pub mod layout;
pub mod messages;
pub mod names;
pub mod outbox;
pub mod services;
pub mod time;
pub mod wait;

pub use codes::{
    AgentExit, BridgeExit, CommandKind, ControlKind, EventKind, OrchestratorExit, Phase, PlantExit,
    ReplyStatus, RequestKind, UnknownCode,
};
pub use messages::*;
pub use names::ServiceNames;
pub use services::{Bus, BusError};
pub use wait::WaitMode;

/// Version of the message layouts; bump it with any change to [`messages`].
pub const SCHEMA_VERSION: u32 = 5;

/// Most robots one simulation can hold: the measurement frame has one slot per robot id, so ids
/// run from 0 to `MAX_ROBOTS - 1`. Also sizes every service's port and node limits.
pub const MAX_ROBOTS: usize = 64;
