//! What a newcomer reads in the first hour: each message names the robot, the tick and the real
//! cause, first, in the words README uses; counts read `1 robot`, windows without data `-`.
//! (The Python controller's messages are python/tests/test_cosim.py's.)

use std::time::Duration;

use formation_tests::{add_follower_to, orchestrator, read, scratch_dir, Run};

/// The paper's wedge with robot 2's agent a program of its own named `program`.
fn wedge_with_agent(name: &str, program: &str) -> std::path::PathBuf {
    let dir = scratch_dir(&format!("{name}-scenario"));
    let wedge = read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/wedge-s-curve.toml"
    )));
    let robot2 = "friction = { mu1 = 0.9, mu2 = 0.8, mu3 = 0.2, mu4 = 0.6 }";
    assert!(wedge.contains(robot2));
    let text = wedge.replace(
        robot2,
        &format!("{robot2}\nagent = {{ command = [\"{program}\", \"x.py\"] }}"),
    );
    let path = dir.join("typo.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_typo_in_an_agent_command_is_the_first_line_naming_the_program_and_the_path() {
    let scenario = wedge_with_agent("msg-typo", "pyhton3");
    let out = Run::spawn("msg-typo")
        .scenario(&scenario)
        .duration(1.0)
        .unchecked()
        .run();
    assert_eq!(out.code(), Some(2), "bad input: {}", out.stderr);
    let path = std::env::var("PATH").unwrap();
    let first = out.stderr.lines().next().unwrap_or_default();
    assert_eq!(
        first,
        format!("error: robot 2's agent: program `pyhton3` not found in PATH ({path})"),
        "{}",
        out.stderr
    );
    assert!(
        !out.stderr.contains("on the way out"),
        "nothing was started, so nothing is cleaned up: {}",
        out.stderr
    );
}

#[test]
fn add_follower_with_a_typo_in_its_command_names_the_program_and_the_path() {
    let mut bg = Run::spawn("msg-typo-join")
        .robots(3)
        .duration(6.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    let add = add_follower_to(
        &sim,
        &[
            "--leader",
            "1",
            "--bearing",
            "180",
            "--command",
            "pyhton3 x.py",
        ],
    );
    // The tool looks the program up in its own PATH, the user's, before it asks.
    let path = std::env::var("PATH").unwrap();
    assert_eq!(add.code(), Some(2), "{}", add.stderr);
    assert_eq!(
        add.stderr.trim_end(),
        format!("error: --command: program `pyhton3` not found in PATH ({path})"),
    );
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.success(), "the run goes on: {}", out.stderr);
}

#[test]
fn the_start_line_names_the_wait_mode_as_readme_does_and_counts_one_robot() {
    let out = Run::spawn("msg-wait")
        .robots(1)
        .formation("column")
        .duration(0.5)
        .run();
    let line = out
        .stderr
        .lines()
        .find(|l| l.starts_with("orchestrator: simulation"))
        .unwrap_or_else(|| panic!("{}", out.stderr));
    assert!(line.contains(": 1 robot (auto wait), plant pid "), "{line}");
    assert!(!out.stderr.contains("spin-nap"), "{}", out.stderr);

    let verbose = Run::spawn("msg-wait-verbose")
        .robots(1)
        .formation("column")
        .duration(0.5)
        .flag("--verbose")
        .run();
    assert!(
        verbose.stderr.contains(": 1 robot (auto wait: spin-nap:"),
        "--verbose shows what auto resolved to: {}",
        verbose.stderr
    );
    let block = Run::spawn("msg-wait-block")
        .robots(2)
        .formation("column")
        .duration(0.5)
        .wait("block")
        .run();
    assert!(
        block.stderr.contains(": 2 robots (block wait), plant pid "),
        "{}",
        block.stderr
    );
}

#[test]
fn a_run_shorter_than_2_s_has_no_settled_window_dash_in_the_table_null_in_summary_json() {
    let out = Run::simulate("msg-short").duration(1.0).run();
    let follower = out
        .stdout
        .lines()
        .find(|l| l.contains("follower"))
        .unwrap_or_else(|| panic!("{}", out.stdout));
    let cells: Vec<&str> = follower.split_whitespace().collect();
    // robot, role, "separation", "(m)", rms, max, rms t>=2s, max t>=2s, final, max|u|
    assert_eq!(&cells[6..8], ["-", "-"], "{follower}");
    assert!(!out.stdout.contains("0.000e0"), "{}", out.stdout);
    let summary: serde_json::Value = serde_json::from_str(&out.file("summary.json")).unwrap();
    let separation = &summary["robots"][1]["errors"]["separation"];
    assert!(separation["rms_after_2s"].is_null(), "{separation}");
    assert!(separation["max_abs_after_2s"].is_null(), "{separation}");
    assert!(separation["rms"].as_f64().unwrap() > 0.0, "{separation}");

    let long = Run::simulate("msg-long").duration(2.5).run();
    let summary: serde_json::Value = serde_json::from_str(&long.file("summary.json")).unwrap();
    let separation = &summary["robots"][1]["errors"]["separation"];
    assert!(
        separation["rms_after_2s"].as_f64().unwrap() > 0.0,
        "a window with data has its number: {separation}"
    );
}

#[test]
fn robots_0_says_a_formation_needs_a_leader() {
    for flags in [
        &["simulate", "--robots", "0"][..],
        &["simulate", "--robots", "0", "--formation", "wedge"][..],
        &["spawn", "--robots", "0", "--formation", "column"][..],
    ] {
        let out = orchestrator(flags);
        assert_eq!(out.code(), Some(2), "{flags:?}: {}", out.stderr);
        assert!(
            out.stderr
                .contains("--robots 0: a formation needs at least 1 robot (a leader); give --robots 1 or more"),
            "{flags:?}: {}",
            out.stderr
        );
        assert!(!out.stderr.contains("to generate 0"), "{}", out.stderr);
    }
    let out = orchestrator(&["simulate", "--robots", "1"]);
    assert_eq!(out.code(), Some(2));
    assert!(
        out.stderr.contains(
            "--robots 1: scenario wedge-s-curve has 3 robots (add --formation wedge|column|tree to generate 1 robot)"
        ),
        "{}",
        out.stderr
    );
}
