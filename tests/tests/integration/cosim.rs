//! The multi-process co-simulation as a user runs it: `orchestrator spawn` against the
//! single-process `simulate`, byte for byte, in every wait mode (`formation_tests::Conformance`);
//! its processes and names (the faults are in `faults.rs`).

use std::time::Duration;

use formation_tests::{bus_leftovers, process_alive, Conformance, Run, WAIT_MODES};

/// `spawn` in every wait mode writes `simulate`'s files of `scenario`, byte for byte, and
/// prints the summary.
fn spawn_matches_simulate_in_every_wait_mode(name: &str, scenario: &str, duration: f64) {
    let runs = Conformance::new(name)
        .waits(WAIT_MODES)
        .check(|run| run.robots(3).scenario(scenario).duration(duration));
    let ticks = (duration / 0.001).round() as usize + 1;
    let lines = runs.reference.file("trajectory.csv").lines().count();
    assert_eq!(lines, 1 + 3 * ticks, "a header and every tick of the run");
    for (wait, spawn) in &runs.spawns {
        let stdout = &spawn.stdout;
        assert!(
            stdout.contains("separation (m)"),
            "--wait {wait}: the summary is printed:\n{stdout}"
        );
    }
}

#[test]
fn the_s_curve_wedge_is_the_same_bytes_in_simulate_and_spawn_in_every_wait_mode() {
    spawn_matches_simulate_in_every_wait_mode("match-s-curve", "wedge-s-curve", 20.0);
}

#[test]
fn the_right_angle_wedge_is_the_same_bytes_in_simulate_and_spawn_in_every_wait_mode() {
    spawn_matches_simulate_in_every_wait_mode("match-right-angle", "wedge-right-angle", 10.0);
}

#[test]
fn plant_and_agents_are_separate_processes_and_all_end() {
    let mut bg = Run::spawn("processes")
        .robots(3)
        .wait("block")
        .duration(20.0)
        .start();
    let kids = bg.wait_for_children();
    let pids: Vec<u32> = kids.iter().map(|(p, _)| *p).collect();
    assert_eq!(pids.len(), 4, "{kids:?}");
    let mut distinct = pids.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 4);
    let out = bg.wait(Duration::from_secs(120));
    for pid in pids {
        assert!(!process_alive(pid), "process {pid} outlived the run");
    }
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
    assert_eq!(out.rows().len(), 3 * 20_001);
}

#[test]
fn two_names_run_side_by_side_and_a_taken_name_is_refused() {
    // The first runs until stopped, so it is surely running while the others start.
    let mut first = Run::spawn("names/a")
        .robots(3)
        .realtime(1.0)
        .duration(f64::INFINITY)
        .unchecked()
        .start();
    first.wait_for_children();
    let a = first.sim().to_string();
    // A second name runs beside the first (the run fails the test unless it exits 0).
    let other = Run::spawn("names/b")
        .robots(3)
        .wait("block")
        .duration(1.0)
        .run();
    let same = Run::spawn("names/c")
        .sim(&a)
        .robots(3)
        .wait("block")
        .duration(1.0)
        .unchecked()
        .run();
    assert_eq!(same.code(), Some(3));
    let err = &same.stderr;
    assert!(
        err.contains(&format!(
            "a simulation named `{a}` is already running (orchestrator pid {})",
            first.pid()
        )),
        "{err}"
    );
    assert!(
        !same.path("trajectory.csv").exists(),
        "the refused run wrote nothing"
    );
    first.signal(libc::SIGINT);
    assert_eq!(first.wait(Duration::from_secs(20)).code(), Some(130));
    assert_eq!(bus_leftovers(&a), Vec::<String>::new());
    assert_eq!(bus_leftovers(other.sim()), Vec::<String>::new());
}

#[test]
fn robots_must_match_the_scenario() {
    let out = Run::spawn("robots-mismatch").robots(4).unchecked().run();
    assert_eq!(out.code(), Some(2));
    let err = &out.stderr;
    assert!(
        err.contains("--robots 4: scenario wedge-s-curve has 3 robots"),
        "{err}"
    );
}

#[test]
fn more_robots_than_the_bus_holds_is_refused_before_anything_starts() {
    let out = Run::spawn("too-many")
        .robots(65)
        .formation("column")
        .arg("--max-robots", "64")
        .unchecked()
        .run();
    assert_eq!(out.code(), Some(2));
    let err = &out.stderr;
    assert!(
        err.contains(
            "error: --robots 65 --formation column: robots: 65 robots, more than the 64 (ids 0 to 63) this co-simulation holds (spawn --max-robots, up to 10,000)"
        ),
        "{err}"
    );
    assert!(!out.path("trajectory.csv").exists());
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}
