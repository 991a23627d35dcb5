//! `orchestrator simulate` as a user runs it: outputs written, the resolved scenario reproduces
//! the run byte for byte, bad input exits 2 with a message naming the file.

use formation_tests::{orchestrator, read, scratch_dir};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn simulate_writes_outputs_and_the_resolved_scenario_reproduces_them() {
    let dir = scratch_dir("simulate_reproduces");
    for no_nn in [false, true] {
        let (a, b) = (dir.join(format!("a{no_nn}")), dir.join(format!("b{no_nn}")));
        let mut args = vec![
            "simulate",
            "--scenario",
            "wedge-s-curve",
            "--duration",
            "3",
            "--out",
            s(&a),
        ];
        if no_nn {
            args.push("--no-nn");
        }
        let out = orchestrator(&args);
        assert!(out.status.success());
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            stdout.contains("separation (m)") && stdout.contains("position (m)"),
            "{stdout}"
        );

        let scenario = read(&a.join("scenario.toml"));
        assert!(scenario.contains("duration = 3.0"), "{scenario}");
        assert!(
            scenario.contains(&format!("neural_network = {}", !no_nn)),
            "{scenario}"
        );
        assert!(
            scenario.contains("k3 = 6.65"),
            "defaults are written out:\n{scenario}"
        );

        let again = orchestrator(&[
            "simulate",
            "--scenario",
            s(&a.join("scenario.toml")),
            "--out",
            s(&b),
        ]);
        assert!(again.status.success());
        for file in ["trajectory.csv", "scenario.toml", "summary.json"] {
            assert!(
                read(&a.join(file)) == read(&b.join(file)),
                "{file} differs between the run and its replay"
            );
        }

        let csv = read(&a.join("trajectory.csv"));
        assert_eq!(csv.lines().count(), 1 + 3 * 3001);
        let summary: serde_json::Value =
            serde_json::from_str(&read(&a.join("summary.json"))).unwrap();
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
    }
    let with = read(&dir.join("afalse/trajectory.csv"));
    let without = read(&dir.join("atrue/trajectory.csv"));
    assert!(with != without, "--no-nn must change the voltages");
}

#[test]
fn a_bad_scenario_exits_2_naming_file_and_field() {
    let dir = scratch_dir("simulate_bad");
    let file = dir.join("typo.toml");
    let text = agents::scenario::BUILTIN[0]
        .1
        .replace("bearing_deg = -120.0", "bearing_dg = -120.0");
    std::fs::write(&file, text).unwrap();
    let out = orchestrator(&[
        "simulate",
        "--scenario",
        s(&file),
        "--out",
        s(&dir.join("out")),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("typo.toml: robots[2].bearing_dg: unknown field `bearing_dg`"),
        "{err}"
    );

    let out = orchestrator(&[
        "simulate",
        "--duration",
        "1.0005",
        "--out",
        s(&dir.join("out")),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("step: 0.001 s does not divide duration 1.0005 s"),
        "{err}"
    );
}

/// A law picked per robot in the scenario changes that robot only (robots do not interact),
/// in the reference run and in the co-simulation alike.
#[test]
fn a_law_picked_for_one_robot_changes_only_that_robot() {
    let dir = scratch_dir("per-robot-law");
    let file = dir.join("mixed.toml");
    let text = agents::scenario::BUILTIN[0].1.replace(
        "bearing_deg = -120.0",
        "bearing_deg = -120.0\ncontroller = \"paper-no-nn\"",
    );
    std::fs::write(&file, text).unwrap();
    let (paper, mixed, cosim) = (dir.join("paper"), dir.join("mixed"), dir.join("cosim"));
    assert!(
        orchestrator(&["simulate", "--duration", "6", "--out", s(&paper)])
            .status
            .success()
    );
    assert!(orchestrator(&[
        "simulate",
        "--scenario",
        s(&file),
        "--duration",
        "6",
        "--out",
        s(&mixed)
    ])
    .status
    .success());
    let sim = formation_tests::sim_name("per-robot-law");
    assert!(orchestrator(&[
        "spawn",
        "--scenario",
        s(&file),
        "--duration",
        "6",
        "--sim",
        &sim,
        "--out",
        s(&cosim)
    ])
    .status
    .success());
    let robot = |csv: &str, id: &str| -> Vec<String> {
        csv.lines()
            .filter(|l| l.split(',').nth(2) == Some(id))
            .map(str::to_string)
            .collect()
    };
    let (a, b) = (
        read(&paper.join("trajectory.csv")),
        read(&mixed.join("trajectory.csv")),
    );
    assert!(robot(&a, "0") == robot(&b, "0") && robot(&a, "1") == robot(&b, "1"));
    assert!(
        robot(&a, "2") != robot(&b, "2"),
        "robot 2 runs without the NN"
    );
    assert!(
        b == read(&cosim.join("trajectory.csv")),
        "the co-simulation runs the same laws"
    );
    assert!(read(&mixed.join("scenario.toml")).contains("controller = \"paper-no-nn\""));
}
