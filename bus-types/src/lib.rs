//! The protocol of the formation co-simulation: every message that crosses a process boundary,
//! the service names, and the one place that sizes and opens each iceoryx2 service. It depends
//! on iceoryx2, serde and thiserror only, so that a foreign agent or a tool can build on it
//! without the simulator; the conversions to the simulator's own types live with those types
//! (`lockstep::wire`).
//!
//! The messages are grouped by who sends them to whom: [`plant_to_agent`] (the measurement
//! frame), [`agent_to_agent`] (shares), [`agent_to_plant`] (commands), [`orchestrator_to_plant`]
//! and [`plant_to_orchestrator`] (membership, status, bench figures), [`orchestrator_to_agent`]
//! (an agent's command line, and a joiner handed to a group), [`tool_to_orchestrator`] and [`orchestrator_to_tool`] (join and
//! removal requests), [`orchestrator_to_host`] and [`host_to_orchestrator`] (robots on other
//! hosts).
//!
//! All bus payloads are `#[repr(C)]` (the measurement frame and the commands are slices of
//! them, sized per run), plain `f64`/`u64`/`u32`, with the tick in each
//! and explicit padding; their sizes and alignments are pinned at compile time. Every service
//! carries the attribute `formation.schema = SCHEMA_VERSION`, which openers require, so a binary
//! built from another layout fails loudly at start instead of misreading bytes.
#![warn(missing_docs)]

pub mod agent_to_agent;
pub mod agent_to_plant;
pub mod codes;
pub mod host_to_orchestrator;
pub mod layout;
pub mod names;
pub mod orchestrator_to_agent;
pub mod orchestrator_to_host;
pub mod orchestrator_to_plant;
pub mod orchestrator_to_tool;
pub mod outbox;
pub mod plant_to_agent;
pub mod plant_to_orchestrator;
pub mod services;
pub mod text;
pub mod time;
pub mod tool_to_orchestrator;
pub mod wait;

pub use agent_to_agent::*;
pub use agent_to_plant::*;
pub use codes::{
    AgentExit, BridgeExit, CommandKind, ControlKind, EventKind, OrchestratorExit, Phase, PlantExit,
    ReplyStatus, RequestKind, UnknownCode,
};
pub use names::ServiceNames;
pub use orchestrator_to_agent::{AgentArgs, GroupJoin, JoinSlot};
pub use orchestrator_to_plant::*;
pub use orchestrator_to_tool::*;
pub use plant_to_agent::*;
pub use plant_to_orchestrator::*;
pub use services::{close_inherited_files_on_exec, Bus, BusError, Capacity};
pub use tool_to_orchestrator::*;
pub use wait::WaitMode;

/// Version of the message layouts; bump it with any change to a bus payload.
pub const SCHEMA_VERSION: u32 = 7;

/// Most robots any simulation can hold: robot ids run from 0 to `MAX_ROBOTS - 1`. How many one
/// simulation holds is set when it starts ([`Capacity`]), and sizes its measurement frame and
/// its services.
pub const MAX_ROBOTS: usize = 10_000;
