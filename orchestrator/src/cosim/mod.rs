//! The multi-process co-simulation (`spawn`): the processes of a run and their command lines
//! ([`launcher`], [`children`], with robots on other hosts through [`remote`]), the
//! orchestrator's own bus ports ([`simbus`]) and the open files they need ([`open_files`]), and the run loop that watches them, answers join
//! and removal requests and decides how the run ends ([`watch`], with the robots and their
//! agents' lives in [`roster`]).

pub mod children;
pub mod launcher;
pub mod open_files;
pub mod remote;
pub mod roster;
pub mod simbus;
pub mod watch;
