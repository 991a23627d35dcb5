//! Helpers of the integration tests: in-process runs, and the real binaries driven as a user
//! would, every command printed and its output shown when it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use agents::Scenario;
use orchestrator::reference_run::ReferenceRun;
use plant::log::TrajectoryRow;

/// Every row of a scenario run in this process, optionally shortened to `duration` s.
pub fn reference_rows(scenario: &str, duration: Option<f64>) -> Vec<TrajectoryRow> {
    let mut s = Scenario::load(scenario).expect("built-in scenario loads");
    if let Some(d) = duration {
        s.duration = d;
    }
    let mut run = ReferenceRun::new(&s);
    let mut rows = Vec::new();
    while run.step(&mut rows).expect("controllers step") {}
    rows
}

/// Directory holding the workspace's binaries (`target/debug` or `target/release`): the test
/// executable lives in its `deps/` subfolder.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir");
    deps.parent().expect("profile dir").to_path_buf()
}

/// Path of a workspace binary; panics with a hint when it was not built.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: build the workspace first (cargo build --workspace, or run the tests with cargo test --workspace)",
        p.display()
    );
    p
}

/// A fresh, empty scratch directory for one test, under the target directory.
pub fn scratch_dir(test: &str) -> PathBuf {
    let d = bin_dir().join("test-scratch").join(test);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// Runs `orchestrator` with `args`, printing the command; returns its output.
pub fn orchestrator(args: &[&str]) -> Output {
    run(Command::new(bin("orchestrator")).args(args))
}

/// Runs a command, printing it and, afterwards, everything it wrote.
pub fn run(cmd: &mut Command) -> Output {
    eprintln!("$ {cmd:?}");
    let out = cmd.output().expect("command starts");
    eprintln!(
        "exit: {:?}\n--- stdout\n{}--- stderr\n{}---",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Reads a file as text, with its path in the panic message.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Rows of a `trajectory.csv`.
pub fn read_rows(path: &Path) -> Vec<TrajectoryRow> {
    plant::log::parse_trajectory(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `|a - b| / max(1, |b|)`, the scaled difference the issue asks for.
pub fn scaled_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}
