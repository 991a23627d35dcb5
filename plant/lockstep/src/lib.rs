//! The tick core of the formation co-simulation: docs/model.md §7, one tick in order, written once
//! as plain code that every runner drives.
//!
//! - [`TickCore`] is the plant's side: at each tick boundary it applies membership changes
//!   ([`membership`]), then measures every robot (step 1, with the sanity checks), accepts each
//!   robot's [`Command`] for the tick (with its checks), builds the log rows and integrates
//!   (step 4).
//! - [`Agent`] is one robot's side (steps 2 and 3): from its [`RobotMeasurement`] and its
//!   leader's [`Share`](agents::Share), heard through the simulated link, it runs the robot's
//!   [`Controller`](agents::Controller) and answers with its [`Command`].
//!
//! The runners only decide how measurements reach the agents and how commands come back: a
//! function call (`orchestrator simulate`), iceoryx2 (the `plant` and `agent` processes), or Unix
//! sockets (the bench's baseline). Because they all call this code, their logs agree byte for
//! byte. Nothing here does IO, reads a clock or touches a bus; the one notion of time is the
//! [`Instant`](std::time::Instant) a driver passes in for the join timeout. Two modules serve
//! the runners beside the core: [`wire`] converts to and from the bus's messages, and [`bench`]
//! holds the bench's clocks (the one place that reads them); [`summary`] is `summary.json`, computed
//! by the runner from every tick's rows.
#![warn(missing_docs)]

pub mod agent;
pub mod bench;
pub mod command;
pub mod log;
pub mod membership;
pub mod rows;
pub mod summary;
pub mod tick;
pub mod wire;

pub use agent::Agent;
pub use command::{Command, RobotMeasurement};
pub use membership::{Change, Hello, JoinRequest, Leave, Refusal};
pub use rows::{RowsSlice, TickRows};
pub use tick::{Rejection, TickCore};
