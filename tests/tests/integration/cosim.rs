//! The multi-process co-simulation as a user runs it: `orchestrator spawn` against the
//! single-process `simulate`, byte for byte, in every wait mode; its processes and names (the
//! faults are in `faults.rs`).

use std::time::Duration;

use formation_tests::{
    bus_leftovers, orchestrator, process_alive, read, read_rows, scratch_dir, sim_name, spawn_3,
    wait_for_children, Background,
};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

/// `spawn` writes the same `trajectory.csv` as `simulate`, byte for byte.
fn spawn_matches_simulate(scenario: &str, duration: &str, wait: &str) {
    let test = format!("match-{scenario}-{wait}");
    let dir = scratch_dir(&test);
    let (reference, cosim) = (dir.join("simulate"), dir.join("spawn"));
    let sim = sim_name(&test);
    let out = orchestrator(&[
        "simulate",
        "--scenario",
        scenario,
        "--duration",
        duration,
        "--out",
        s(&reference),
    ]);
    assert!(out.status.success());
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--scenario",
        scenario,
        "--duration",
        duration,
        "--wait",
        wait,
        "--sim",
        &sim,
        "--out",
        s(&cosim),
    ]);
    assert!(out.status.success(), "spawn failed");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("separation (m)"),
        "the summary is printed:\n{stdout}"
    );
    let (a, b) = (
        read(&reference.join("trajectory.csv")),
        read(&cosim.join("trajectory.csv")),
    );
    assert!(a.lines().count() > 1000);
    if a != b {
        let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
        panic!("trajectory.csv differs from simulate's, first at line {first:?}");
    }
    assert_eq!(
        read(&reference.join("summary.json")),
        read(&cosim.join("summary.json"))
    );
    assert!(
        read(&reference.join("adaptation.csv")) == read(&cosim.join("adaptation.csv")),
        "adaptation.csv differs from simulate's"
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn s_curve_spawn_equals_simulate_block() {
    spawn_matches_simulate("wedge-s-curve", "20", "block");
}

#[test]
fn s_curve_spawn_equals_simulate_spin() {
    spawn_matches_simulate("wedge-s-curve", "20", "spin");
}

#[test]
fn s_curve_spawn_equals_simulate_auto() {
    spawn_matches_simulate("wedge-s-curve", "20", "auto");
}

#[test]
fn right_angle_spawn_equals_simulate_block() {
    spawn_matches_simulate("wedge-right-angle", "10", "block");
}

#[test]
fn right_angle_spawn_equals_simulate_spin() {
    spawn_matches_simulate("wedge-right-angle", "10", "spin");
}

#[test]
fn right_angle_spawn_equals_simulate_auto() {
    spawn_matches_simulate("wedge-right-angle", "10", "auto");
}

#[test]
fn plant_and_agents_are_separate_processes_and_all_end() {
    let dir = scratch_dir("processes");
    let sim = sim_name("processes");
    let mut bg = spawn_3(&dir, &sim, "out", &["--wait", "block", "--duration", "20"]);
    let kids = wait_for_children(&bg);
    let pids: Vec<u32> = kids.iter().map(|(p, _)| *p).collect();
    assert_eq!(pids.len(), 4, "{kids:?}");
    let mut distinct = pids.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 4);
    let out = bg.wait(Duration::from_secs(120));
    assert!(out.status.success());
    for pid in pids {
        assert!(!process_alive(pid), "process {pid} outlived the run");
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
    assert_eq!(read_rows(&dir.join("out/trajectory.csv")).len(), 3 * 20_001);
}

#[test]
fn two_names_run_side_by_side_and_a_taken_name_is_refused() {
    let dir = scratch_dir("names");
    let (a, b) = (sim_name("names-a"), sim_name("names-b"));
    // The first runs until stopped, so it is surely running while the others start.
    let mut first = Background::start(
        &dir,
        &[
            "spawn",
            "--robots",
            "3",
            "--realtime",
            "1",
            "--duration",
            "inf",
            "--sim",
            &a,
            "--out",
            s(&dir.join("a")),
        ],
    );
    wait_for_children(&first);
    let other = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--wait",
        "block",
        "--duration",
        "1",
        "--sim",
        &b,
        "--out",
        s(&dir.join("b")),
    ]);
    assert!(
        other.status.success(),
        "a second name runs beside the first"
    );
    let same = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--wait",
        "block",
        "--duration",
        "1",
        "--sim",
        &a,
        "--out",
        s(&dir.join("c")),
    ]);
    assert_eq!(same.status.code(), Some(3));
    let err = String::from_utf8_lossy(&same.stderr);
    assert!(
        err.contains(&format!(
            "a simulation named `{a}` is already running (orchestrator pid {})",
            first.pid()
        )),
        "{err}"
    );
    assert!(
        !dir.join("c/trajectory.csv").exists(),
        "the refused run wrote nothing"
    );
    unsafe {
        libc::kill(first.pid() as i32, libc::SIGINT);
    }
    assert_eq!(first.wait(Duration::from_secs(20)).status.code(), Some(130));
    assert_eq!(bus_leftovers(&a), Vec::<String>::new());
    assert_eq!(bus_leftovers(&b), Vec::<String>::new());
}

#[test]
fn robots_must_match_the_scenario() {
    let dir = scratch_dir("robots-mismatch");
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "4",
        "--sim",
        &sim_name("mismatch"),
        "--out",
        s(&dir),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--robots 4: scenario wedge-s-curve has 3 robots"),
        "{err}"
    );
}

#[test]
fn more_robots_than_the_bus_holds_is_refused_before_anything_starts() {
    let dir = scratch_dir("too-many");
    let sim = sim_name("too-many");
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "65",
        "--formation",
        "column",
        "--sim",
        &sim,
        "--out",
        s(&dir),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("robot id 64 is above the bus limit: a co-simulation holds robot ids 0 to 63"),
        "{err}"
    );
    assert!(!dir.join("trajectory.csv").exists());
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}
