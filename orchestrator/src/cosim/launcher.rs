//! The command lines of a co-simulation's processes, and the binaries behind them.

use std::path::{Path, PathBuf};
use std::process::Command;

use std::collections::BTreeMap;

use bus_types::{AgentArgs, JoinSlot, WaitMode};
use scenario::AgentCommand;

use crate::run_config::SpawnConfig;
use crate::setup::OutDir;

/// The command lines of the plant and the agents of one simulation.
#[derive(Debug, Clone)]
pub struct Launcher {
    bin_dir: PathBuf,
    sim: String,
    scenario: PathBuf,
    wait: WaitMode,
    /// The robots of the scenario that name their own agent process.
    own: BTreeMap<u32, AgentCommand>,
    /// The one CPU every process runs on, when the placement says so.
    pub cpu: Option<usize>,
}

impl Launcher {
    /// The launcher of `config`'s processes, which wait in `wait` mode (on `cpu`, if one).
    pub fn new(config: &SpawnConfig, out: &OutDir, wait: WaitMode, cpu: Option<usize>) -> Self {
        Self {
            bin_dir: config.bin_dir.clone(),
            sim: config.sim.clone(),
            // Absolute: an agent of its own runs in its scenario's folder.
            scenario: std::path::absolute(out.scenario()).unwrap_or_else(|_| out.scenario()),
            wait,
            own: config
                .run
                .scenario
                .robots
                .iter()
                .filter_map(|r| Some((r.id, r.agent.clone()?)))
                .collect(),
            cpu,
        }
    }

    /// The plant of `config`, writing its logs into `out`.
    pub fn plant(&self, config: &SpawnConfig, out: &OutDir) -> Command {
        let mut c = Command::new(self.bin_dir.join("plant"));
        c.arg("--sim")
            .arg(&self.sim)
            .arg("--config")
            .arg(out.plant_config())
            .arg("--log")
            .arg(out.trajectory())
            .arg("--summary")
            .arg(out.summary())
            .arg("--scenario-name")
            .arg(&config.run.scenario.name)
            .arg("--wait")
            .arg(self.wait.to_string())
            .arg("--tick-timeout")
            .arg(config.tick_timeout.as_secs_f64().to_string())
            .arg("--max-robots")
            .arg(config.capacity.robots.to_string());
        if config.plant_threads != 0 {
            c.arg("--threads").arg(config.plant_threads.to_string());
        }
        if let Some(s) = config.plant_startup_timeout() {
            c.arg("--startup-timeout").arg(s.as_secs_f64().to_string());
        }
        if config.run.realtime.is_some() {
            c.arg("--paced");
        }
        let log = config.run.log;
        if log != lockstep::log::LogOptions::default() {
            c.arg("--log-format")
                .arg(log.format.to_string())
                .arg("--log-every")
                .arg(log.every.to_string());
        }
        if !config.run.scenario.link.is_perfect() {
            c.arg("--link-log").arg(out.link());
        }
        if config.run.scenario.may_warn() {
            c.arg("--warnings-log").arg(out.warnings());
        }
        if let Some(b) = &config.bench {
            c.arg("--bench-out")
                .arg(&b.report)
                .arg("--warmup")
                .arg(b.warmup.to_string());
        }
        c
    }

    /// The agent of robot `id`: the process its scenario robot names, or `own` (a joiner's), or
    /// the built-in `agent`; a robot not in the scenario joins with `join`. Every agent gets the
    /// same arguments.
    pub fn agent(&self, id: u32, join: Option<JoinSlot>, own: Option<&AgentCommand>) -> Command {
        let mut c = self.program(own.or_else(|| self.own.get(&id)));
        c.args(
            AgentArgs {
                sim: self.sim.clone(),
                scenario: self.scenario.to_string_lossy().into_owned(),
                robots: vec![id],
                wait: self.wait,
                join,
            }
            .command_line(),
        );
        c
    }

    /// The agent process of a group of the scenario's robots (`[[groups]]`, `spawn
    /// --robots-per-agent`): one process running every robot of `robots`, the program of the
    /// group (its robots' own, which validation made one) or the built-in `agent`, with
    /// `--robot ID` once per robot.
    pub fn group(&self, robots: &[u32]) -> Command {
        let mut c = self.program(robots.first().and_then(|id| self.own.get(id)));
        c.args(
            AgentArgs {
                sim: self.sim.clone(),
                scenario: self.scenario.to_string_lossy().into_owned(),
                robots: robots.to_vec(),
                wait: self.wait,
                join: None,
            }
            .command_line(),
        );
        c
    }

    /// The program `own` names, with its first arguments and environment, or the built-in
    /// `agent`.
    fn program(&self, own: Option<&AgentCommand>) -> Command {
        match own {
            Some(a) => {
                // The program and every argument that names a file beside the scenario file
                // (`./my-agent`, `my_agent.py`) are that file; anything else is as written (a
                // program without a `/` is looked up in PATH by `Command` itself). The agent
                // runs in the orchestrator's folder, where iceoryx2 finds its configuration
                // (`config/iceoryx2.toml`) as the plant does.
                let beside = |word: &String| -> std::ffi::OsString {
                    match &a.dir {
                        Some(dir) if Path::new(word).is_relative() && dir.join(word).is_file() => {
                            dir.join(word).into_os_string()
                        }
                        _ => word.into(),
                    }
                };
                let mut c = Command::new(beside(&a.command[0]));
                c.args(a.command[1..].iter().map(beside)).envs(&a.env);
                c
            }
            None => Command::new(self.bin_dir.join("agent")),
        }
    }

    /// Whether robot `id` runs an agent of its own (`agent.command` in the scenario, its own or
    /// its group's).
    pub fn has_own_agent(&self, id: u32) -> bool {
        self.own.contains_key(&id)
    }
}

/// A command as a user would type it.
pub fn shell_line(c: &Command) -> String {
    let mut parts = vec![c.get_program().to_string_lossy().into_owned()];
    parts.extend(c.get_args().map(|a| a.to_string_lossy().into_owned()));
    parts.join(" ")
}

/// Makes sure `plant` and `agent` (and, for a run with robots on other hosts, `remote`:
/// `formation-host`) are in `bin_dir`. Under `cargo run -p orchestrator` (which builds only
/// this package) missing ones are built with the same cargo and profile first; zenoh, which the
/// bridge needs, takes minutes to build, so it is built only for a run that needs it.
pub fn ensure_binaries(bin_dir: &Path, remote: bool) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let wanted: &[&str] = if remote {
        &["plant", "agent", "formation-host"]
    } else {
        &["plant", "agent"]
    };
    let missing: Vec<&str> = wanted
        .iter()
        .copied()
        .filter(|b| !bin_dir.join(b).exists())
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    let hint = format!(
        "{} missing in {}: build the workspace first (cargo build --release), or point --bin-dir at them",
        missing.join(" and "),
        bin_dir.display()
    );
    // `cargo run` sets CARGO; the profile is the name of the binaries' directory.
    let Some(cargo) = std::env::var_os("CARGO") else {
        anyhow::bail!(hint);
    };
    let mut cmd = Command::new(cargo);
    // With the orchestrator in the same build, so that cargo resolves every dependency as it
    // did for `cargo run -p orchestrator` and compiles only the two binaries.
    cmd.args([
        "build",
        "-p",
        "orchestrator",
        "-p",
        "plant-process",
        "-p",
        "agent-runtime",
    ]);
    if remote {
        cmd.args(["-p", "formation-hosts"]);
    }
    match bin_dir.file_name().and_then(|n| n.to_str()) {
        Some("release") => {
            cmd.arg("--release");
        }
        Some("debug") => {}
        Some(profile) => {
            cmd.args(["--profile", profile]);
        }
        None => anyhow::bail!(hint),
    }
    eprintln!(
        "orchestrator: first run in {}: building {} (cargo {})",
        bin_dir.display(),
        missing.join(" and "),
        cmd.get_args()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ")
    );
    let status = cmd.status().context("cannot run cargo")?;
    if !status.success() || wanted.iter().any(|b| !bin_dir.join(b).exists()) {
        anyhow::bail!(hint);
    }
    Ok(())
}
