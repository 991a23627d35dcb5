//! Robots' agents on other hosts: a small relay of the formation co-simulation's lockstep over
//! zenoh, between the bus of the host that runs the plant (A) and the bus of a host that runs some
//! robots' agents (B).
//!
//! - On B, `formation-host serve --name B` (a daemon, [`serve`]) waits for simulations. For each,
//!   it creates on B's own iceoryx2 the agent-side services of the simulation under the name
//!   `{sim}.B` ([`bus_types::ServiceNames::on_host`]), with the schema attribute, starts the
//!   robots' agents itself (the same programs and arguments the orchestrator gives local ones,
//!   in block mode), reaps them, and relays their bytes.
//! - On A, the orchestrator starts one `formation-host bridge` per remote host ([`bridge`]): it
//!   finds the daemon, hands it the resolved scenario and the robots to run, and relays.
//!
//! On zenoh travel only the bus's own `#[repr(C)]` messages ([`wire`]): measurement frames
//! A to B, commands (hellos and voltages, with their `pid` and `schema` unchanged) B to A, and the
//! shares a follower on the other side needs. Lockstep makes the logs independent of the
//! latency: a run with remote agents writes the same bytes as a local one.
#![warn(missing_docs)]

pub mod bridge;
pub mod keys;
pub mod pairing;
pub mod ping;
pub mod programs;
pub mod remote_agents;
pub mod secrets;
pub mod serve;
pub mod wire;
pub mod zconf;
