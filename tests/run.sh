#!/usr/bin/env bash
# README's test command: every test of the project, on a fresh machine, in one command.
#   1. the Rust workspace: `cargo build --workspace --release --all-targets` first, because
#      `cargo test` builds a package's binaries only when that package has integration tests of
#      its own (the `formation-host` binary of formation-hosts has none, and the tests drive it;
#      `--all-targets` keeps the features cargo test unifies, so nothing is built twice), then
#      `cargo test --workspace --release`, and the example agent outside the workspace;
#   2. the Python agents (`python/run-tests.sh`: a venv from PyPI under target/python-venv, the
#      package of python/, pytest), against the release binaries just built.
# Output goes to the terminal; a copy of each part's log is in target/test-logs/.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p target/test-logs
cargo build --workspace --release --all-targets
cargo test --workspace --release 2>&1 | tee target/test-logs/cargo.log
# The integration tests build agents/examples/slot-tracker on first use; build it here too so a
# later `cargo test` run alone finds it.
CARGO_TARGET_DIR="$PWD/target" cargo build --release --quiet \
  --manifest-path agents/examples/slot-tracker/Cargo.toml
python/run-tests.sh "$PWD/target/python-venv" 2>&1 | tee target/test-logs/python.log
