//! The controllers of the formation co-simulation, as plain code: the [`Controller`] trait every
//! law implements, the paper's leader and follower laws, the RBF network and its adaptation, the
//! virtual reference robot, the trail follower law for long chains (issue 16), and the simulated
//! leader-follower link.
//!
//! No IO, no clock, no globals, no bus: this crate depends on maths and serde only, so a user's
//! law can be written against it anywhere. Every runner of the tick core (crate `lockstep`)
//! calls the same code, so they agree bit for bit.
#![warn(missing_docs)]

pub mod adaptation;
pub mod controller;
pub mod follower;
pub mod leader;
pub mod link;
pub mod path;
pub mod rbf;
pub mod reference;
pub mod trail;

pub use controller::{
    AdaptationDiagnostics, ControlError, ControlOutput, Controller, Diagnostics, LeaderObservation,
    Observation, ReferenceSample, Share, Warning,
};
pub use link::{HeardShare, LinkReceiver, LinkSettings};
