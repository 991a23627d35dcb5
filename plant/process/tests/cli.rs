//! The `plant` binary documents itself (and is built for the workspace's integration tests).

#[test]
fn help_documents_the_flags() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_plant"))
        .arg("--help")
        .output()
        .expect("plant runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in ["--sim", "--config", "--log", "--wait", "--tick-timeout"] {
        assert!(text.contains(flag), "{flag} missing from:\n{text}");
    }
}

/// Hostile timeouts are refused by name before anything starts (issue 15): no panic of
/// `Duration::from_secs_f64`.
#[test]
fn timeouts_out_of_range_exit_2_naming_the_flag() {
    for (flag, value) in [
        ("--tick-timeout", "-1"),
        ("--tick-timeout", "0"),
        ("--startup-timeout", "nan"),
        ("--startup-timeout", "inf"),
        ("--tick-timeout", "1e300"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_plant"))
            .args(["--config", "none.toml", "--log", "none.csv"])
            .arg(format!("{flag}={value}"))
            .output()
            .expect("plant runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(
            err.contains(flag) && err.contains("is not a number of seconds"),
            "{flag} {value}: {err}"
        );
    }
}
