//! The `agent` binary documents itself (and is built for the workspace's integration tests).

#[test]
fn help_documents_the_flags() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agent"))
        .arg("--help")
        .output()
        .expect("agent runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in ["--sim", "--scenario", "--robot", "--wait"] {
        assert!(text.contains(flag), "{flag} missing from:\n{text}");
    }
}

#[test]
fn an_unknown_robot_id_exits_2_with_the_known_ids() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_agent"))
        .args([
            "--scenario",
            "wedge-s-curve",
            "--robot",
            "9",
            "--sim",
            "agent-cli-test",
        ])
        .output()
        .expect("agent runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("has no robot 9 (robots: 0, 1, 2)"), "{err}");
}

/// A joining robot's slot is checked as a scenario robot's is (issue 15).
#[test]
fn a_joiner_with_a_slot_out_of_bounds_exits_2_naming_it() {
    for (separation, bearing, why) in [
        ("-1", "0", "separation: must be in (0, 1e9] m"),
        ("nan", "0", "separation: must be a finite number (got NaN)"),
        ("2", "1e300", "bearing_deg: must be within ±36000 deg"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_agent"))
            .args([
                "--scenario",
                "wedge-s-curve",
                "--robot",
                "5",
                "--leader",
                "0",
            ])
            .args(["--sim", "agent-cli-test"])
            .arg(format!("--separation={separation}"))
            .arg(format!("--bearing-deg={bearing}"))
            .output()
            .expect("agent runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("robot 5: error: {why}")), "{err}");
    }
}
