//! The cross-crate integration tests, one test binary with a module per subject (the shape of
//! nextest's `integration-tests/tests/integration/main.rs`): one build and link instead of
//! thirteen. A test is named `module::name`; run one module with a filter, e.g.
//! `cargo test --release -p formation-tests --test integration faults::`.
//!
//! The helpers the modules share, and the workspace's types they use, are in `formation_tests`
//! (`tests/src/lib.rs`). Tests of one binary run side by side, so the tests that time how fast a
//! run ends (`faults`) take `formation_tests::exclusive()`: no other test's processes run then.

mod bench;
mod cli_simulate;
mod cosim;
mod faults;
mod formations;
mod group_joins;
mod groups;
mod hostile;
mod hosts;
mod links;
mod messages;
mod one_build;
mod own_controllers;
mod paper;
mod parquet;
mod plots;
mod readme;
mod robustness;
mod scale;
mod scenarios;
mod security;
mod strays;
mod sweep;
mod trail;
mod view;
mod whole_ticks;
