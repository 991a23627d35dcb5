//! README's commands build the workspace once: every part of it that a newcomer builds on its
//! own (the main command's orchestrator, the plant and agent its first run builds, the hosts'
//! daemon) resolves each dependency with the features the whole workspace's build (tests
//! included) gives it, so no build compiles again what an earlier one compiled
//! (`orchestrator/workspace-hack/Cargo.toml`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Each crate (`name vX.Y.Z`) of a build of `packages` with the features cargo resolves for it,
/// over every place it appears (`cargo tree`, which resolves as `cargo build` does).
fn features(selection: &[&str], edges: &str) -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(option_env!("CARGO").unwrap_or("cargo"))
        .current_dir(&root)
        .args(["tree", "--locked", "--offline", "--prefix", "none"])
        .args(["-e", edges, "-f", "{p}|{f}"])
        .args(selection)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree {selection:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut crates: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Some((package, features)) = line.split_once('|') else {
            continue;
        };
        // `name vX.Y.Z (path)`, `name vX.Y.Z (proc-macro)`: the name and version name the crate.
        let mut words = package.split_whitespace();
        let id = format!(
            "{} {}",
            words.next().unwrap_or(""),
            words.next().unwrap_or("")
        );
        let features = features.trim_end_matches(" (*)");
        crates.entry(id).or_default().extend(
            features
                .split(',')
                .filter(|f| !f.is_empty())
                .map(String::from),
        );
    }
    crates
}

#[test]
fn each_build_of_readmes_commands_gives_every_crate_the_workspaces_features() {
    let workspace = features(&["--workspace"], "normal,build,dev");
    let builds: [(&str, &[&str]); 4] = [
        (
            "the main command (cargo run -p orchestrator)",
            &["-p", "orchestrator"],
        ),
        (
            "the plant and agent of the first run",
            &[
                "-p",
                "orchestrator",
                "-p",
                "plant-process",
                "-p",
                "agent-runtime",
            ],
        ),
        ("docs/hosts.md's daemon", &["-p", "formation-hosts"]),
        (
            "docs/hosts.md's one-machine demo",
            &[
                "-p",
                "orchestrator",
                "-p",
                "plant-process",
                "-p",
                "agent-runtime",
                "-p",
                "formation-hosts",
            ],
        ),
    ];
    let mut differ = Vec::new();
    for (what, selection) in builds {
        let build = features(selection, "normal,build");
        assert!(build.len() > 100, "{what}: {} crates", build.len());
        for (id, features) in &build {
            let all = &workspace[id];
            if features != all {
                let missing: Vec<&String> = all.difference(features).collect();
                differ.push(format!("{what}: {id} lacks {missing:?}"));
            }
        }
    }
    assert!(
        differ.is_empty(),
        "these builds would compile crates again with other features; add the features to \
         orchestrator/workspace-hack/Cargo.toml:\n{}",
        differ.join("\n")
    );
}
