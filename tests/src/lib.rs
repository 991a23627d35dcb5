//! Helpers of the integration tests (`tests/tests/integration/`): in-process runs, and the real
//! binaries driven as a user would through [`Run`], each with its own scratch directory and bus
//! name, every command printed and its output shown when it fails.
//!
//! The workspace's types the tests use are named below, once: a test says
//! `formation_tests::Scenario`, not where the type lives in its crate, so that when a crate moves
//! a type this block is the one place to follow it.

mod background;
mod browser;
mod bus;
mod conformance;
mod disk;
mod gate;
mod logs;
mod process;
mod reference;
mod run;
mod wait;

pub use background::Background;
pub use browser::{
    chromium, dump_dom, http_get, port_of, url_in, DomDump, Page, PageRobot, ViewServer,
};
pub use bus::{bus_leftovers, send_command, sweep_dead_nodes, wait_for_a_frame};
pub use conformance::{
    assert_same_output, Agreement, Conformance, LONGEST_SPAWN, RUNNER_OWN, WAIT_MODES,
};
pub use disk::SmallDisk;
pub use gate::{exclusive, Exclusive};
pub use logs::{assert_whole_ticks, lines_of, read, read_rows};
pub use process::{
    agent_of, children_of, connections_to, fault_rng, in_timed_sleep, memory_kib, process_alive,
};
pub use reference::{
    reference_rows, reference_rows_of, reference_rows_with_membership, resolve_flags, scaled_diff,
};
pub use run::{
    add_follower_to, bin_dir, bin_path, binary, binary_command, cargo_build, orchestrator,
    orchestrator_command, orchestrator_with_pid, orchestrator_within, scratch_dir, sim_name,
    slot_tracker, Exit, Finished, Run,
};
pub use wait::{
    deadline_after, wait_until, DEFAULT_STALL, LOAD_MARGIN, STARTUP_TIMEOUT, TICK_TIMEOUT,
};

// The workspace's types and functions the tests use, for the test modules ...
pub use bus_types::time::SLICE;
pub use lockstep::log::{
    parse_adaptation, parse_link, parse_membership, parse_trajectory, MembershipEvent,
    TrajectoryRow,
};
pub use orchestrator::cosim::watch::GRACE as STOP_GRACE;
pub use orchestrator::palette::{robot_colour, PALETTE as ROBOT_PALETTE};
pub use orchestrator::plot::data::RunData;
pub use orchestrator::plot::FIGURES;
pub use orchestrator::reference_run::ReferenceRun;
pub use plant::wrap;
pub use scenario::Scenario;
pub use scenario::BUILTIN as BUILTIN_SCENARIOS;
// ... and for the helpers only.
use bus_types::names::PREFIX as BUS_PREFIX;
use orchestrator::cli::{Cli, Command as CliCommand};
