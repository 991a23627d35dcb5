//! `orchestrator simulate` as a user runs it: outputs written, the resolved scenario reproduces
//! the run byte for byte, bad input exits 2 with a message naming the file.

use formation_tests::{lines_of, scratch_dir, Run, BUILTIN_SCENARIOS};

#[test]
fn simulate_writes_outputs_and_the_resolved_scenario_reproduces_them() {
    scratch_dir("simulate_reproduces");
    let mut trajectories = Vec::new();
    for no_nn in [false, true] {
        let mut run = Run::simulate(&format!("simulate_reproduces/a{no_nn}"))
            .scenario("wedge-s-curve")
            .duration(3.0);
        if no_nn {
            run = run.flag("--no-nn");
        }
        let a = run.run();
        let stdout = &a.stdout;
        assert!(
            stdout.contains("separation (m)") && stdout.contains("position (m)"),
            "{stdout}"
        );

        let scenario = a.file("scenario.toml");
        assert!(scenario.contains("duration = 3.0"), "{scenario}");
        assert!(
            scenario.contains(&format!("neural_network = {}", !no_nn)),
            "{scenario}"
        );
        assert!(
            scenario.contains("k3 = 6.65"),
            "defaults are written out:\n{scenario}"
        );

        let b = Run::simulate(&format!("simulate_reproduces/b{no_nn}"))
            .scenario(a.path("scenario.toml"))
            .run();
        for file in ["trajectory.csv", "scenario.toml", "summary.json"] {
            assert!(
                a.file(file) == b.file(file),
                "{file} differs between the run and its replay"
            );
        }

        let csv = a.file("trajectory.csv");
        assert_eq!(csv.lines().count(), 1 + 3 * 3001);
        let summary: serde_json::Value = serde_json::from_str(&a.file("summary.json")).unwrap();
        let robots = summary["robots"].as_array().unwrap();
        assert_eq!(robots.len(), 3);
        assert_eq!(robots[0]["role"], "leader");
        assert!(robots[0]["errors"]["position"]["rms"].as_f64().unwrap() > 0.0);
        assert!(
            robots[1]["errors"]["separation"]["max_abs_after_2s"]
                .as_f64()
                .unwrap()
                < 0.05
        );
        assert!(robots[2]["max_abs_u"].as_f64().unwrap() > 100.0);
        trajectories.push(csv);
    }
    let [with, without] = &trajectories[..] else {
        unreachable!()
    };
    assert!(with != without, "--no-nn must change the voltages");
}

#[test]
fn a_bad_scenario_exits_2_naming_file_and_field() {
    let run = Run::simulate("simulate_bad/typo").unchecked();
    let file = run.dir().join("typo.toml");
    let text = BUILTIN_SCENARIOS[0]
        .1
        .replace("bearing_deg = -120.0", "bearing_dg = -120.0");
    std::fs::write(&file, text).unwrap();
    let out = run.scenario(&file).run();
    assert_eq!(out.code(), Some(2));
    let err = &out.stderr;
    assert!(
        err.contains("typo.toml: robots[2].bearing_dg: unknown field `bearing_dg`"),
        "{err}"
    );

    let out = Run::simulate("simulate_bad/duration")
        .duration(1.0005)
        .unchecked()
        .run();
    assert_eq!(out.code(), Some(2));
    let err = &out.stderr;
    assert!(
        err.contains("step: 0.001 s does not divide duration 1.0005 s"),
        "{err}"
    );
}

/// A law picked per robot in the scenario changes that robot only (robots do not interact),
/// in the reference run and in the co-simulation alike.
#[test]
fn a_law_picked_for_one_robot_changes_only_that_robot() {
    let file = scratch_dir("per-robot-law").join("mixed.toml");
    let text = BUILTIN_SCENARIOS[0].1.replace(
        "bearing_deg = -120.0",
        "bearing_deg = -120.0\ncontroller = \"paper-no-nn\"",
    );
    std::fs::write(&file, text).unwrap();
    let paper = Run::simulate("per-robot-law/paper").duration(6.0).run();
    let mixed = Run::simulate("per-robot-law/mixed")
        .scenario(&file)
        .duration(6.0)
        .run();
    let cosim = Run::spawn("per-robot-law/cosim")
        .scenario(&file)
        .duration(6.0)
        .run();
    let robot = |csv: &str, id: &str| -> Vec<String> { lines_of(csv, &[id.parse().unwrap()]) };
    let (a, b) = (paper.file("trajectory.csv"), mixed.file("trajectory.csv"));
    assert!(robot(&a, "0") == robot(&b, "0") && robot(&a, "1") == robot(&b, "1"));
    assert!(
        robot(&a, "2") != robot(&b, "2"),
        "robot 2 runs without the NN"
    );
    assert!(
        b == cosim.file("trajectory.csv"),
        "the co-simulation runs the same laws"
    );
    assert!(mixed
        .file("scenario.toml")
        .contains("controller = \"paper-no-nn\""));
}
