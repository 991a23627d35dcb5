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
