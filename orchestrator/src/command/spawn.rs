//! `orchestrator spawn`: the multi-process co-simulation in lockstep over iceoryx2.
//!
//! The orchestrator creates every service, starts the plant and one agent per robot, watches
//! them (see [`crate::watch`]), and turns every way a run can end into one message and one exit
//! code. It is never on the per-tick path: the plant and the agents run the lockstep between
//! themselves.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context as _;
use bus_types::wait::{Placement, WaitPolicy};
use bus_types::{ServiceNames, WaitMode, MAX_ROBOTS};

use crate::children::{current_cpu, ChildProcess, Role};
use crate::exit_codes;
use crate::setup::{BadInput, OutDir, ScenarioFlags};
use crate::simbus::{SimBus, SimBusError};
use crate::summary::SummaryBuilder;
use crate::watch::{Watch, GRACE};

/// Flags of `spawn`.
#[derive(Clone, Debug, clap::Args)]
pub struct SpawnArgs {
    /// Scenario and overrides.
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Output directory: trajectory.csv, adaptation.csv, summary.json, scenario.toml and
    /// plant.toml.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Simulation name: the bus namespace, so that several simulations can run side by side.
    #[arg(long, value_name = "NAME", default_value = "formation", value_parser = bus_types::names::check_sim_name)]
    pub sim: String,
    /// How processes wait for samples: block (events), spin (poll and yield), or auto (poll and
    /// yield, napping after a spin budget that grows with processes per core; block when paced
    /// with --realtime).
    #[arg(long, value_name = "block|spin|auto", default_value = "auto")]
    pub wait: WaitPolicy,
    /// Seconds a robot may take to answer one tick before the run is stopped.
    #[arg(long, value_name = "SECS", default_value_t = 2.0, value_parser = parse_seconds)]
    pub tick_timeout: f64,
    /// Seconds every robot's agent may take to come up (its hello) before tick 0; a hang before
    /// the first tick is named after this [default: 30, or a day with --external].
    #[arg(long, value_name = "SECS", value_parser = parse_seconds)]
    pub startup_timeout: Option<f64>,
    /// Do not start this process (`plant` or a robot id): print its command line and wait for
    /// it to be started by hand (say, under a debugger). Repeatable.
    #[arg(long, value_name = "plant|ID")]
    pub external: Vec<String>,
    /// Pace the ticks to wall-clock time: simulated seconds per wall second (1.0 = real time).
    #[arg(long, value_name = "FACTOR", value_parser = crate::progress::parse_factor)]
    pub realtime: Option<f64>,
    /// Also draw the figures into DIR/plots/ (as `orchestrator plot DIR`).
    #[arg(long)]
    pub plot: bool,
    /// Directory holding the `plant` and `agent` binaries [default: the orchestrator's own].
    #[arg(long, value_name = "DIR", env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Benchmark (used by `bench`): the plant times every tick after --warmup and writes the
    /// figures here.
    #[arg(long, value_name = "FILE", hide = true)]
    pub bench_out: Option<PathBuf>,
    /// Benchmark (used by `bench`): ticks before timing starts.
    #[arg(long, value_name = "TICKS", hide = true, default_value_t = 0)]
    pub warmup: u64,
    /// Print nothing but errors while running (used by `bench`).
    #[arg(long, hide = true)]
    pub quiet: bool,
}

/// How a co-simulation ended.
pub struct SpawnOutcome {
    /// Exit code for the orchestrator.
    pub code: u8,
    /// The summary of what was logged, if the log could be read.
    pub summary: Option<crate::summary::Summary>,
    /// What to tell the user.
    pub message: String,
}

/// The command lines of the plant and the agents of one simulation.
pub struct Launcher {
    bin_dir: PathBuf,
    sim: String,
    scenario: PathBuf,
    wait: WaitMode,
    /// The one CPU every process runs on, when the placement says so.
    pub cpu: Option<usize>,
}

/// How a joining follower is placed: leader, separation (m), bearing (deg).
#[derive(Debug, Clone, Copy)]
pub struct JoinLink {
    /// The leader's id.
    pub leader: u32,
    /// Desired separation, in m.
    pub separation: f64,
    /// Desired bearing, in degrees.
    pub bearing_deg: f64,
}

impl Launcher {
    /// The agent of robot `id`; a robot not in the scenario joins with `join`.
    pub fn agent(&self, id: u32, join: Option<JoinLink>) -> Command {
        let mut c = Command::new(self.bin_dir.join("agent"));
        c.arg("--sim")
            .arg(&self.sim)
            .arg("--scenario")
            .arg(&self.scenario)
            .arg("--robot")
            .arg(id.to_string())
            .arg("--wait")
            .arg(self.wait.to_string());
        if let Some(j) = join {
            c.arg("--leader")
                .arg(j.leader.to_string())
                .arg("--separation")
                .arg(j.separation.to_string())
                .arg("--bearing-deg")
                .arg(j.bearing_deg.to_string());
        }
        c
    }
}

/// Runs the co-simulation.
pub fn run(args: &SpawnArgs) -> anyhow::Result<SpawnOutcome> {
    let scenario = args.scenario.resolve()?;
    if let Some(r) = scenario.robots.iter().find(|r| r.id as usize >= MAX_ROBOTS) {
        return Err(bad_input(format!(
            "robot id {} is above the bus limit: a co-simulation holds robot ids 0 to {} ({MAX_ROBOTS} robots)",
            r.id,
            MAX_ROBOTS - 1
        )));
    }
    let externals = Externals::parse(&args.external, &scenario)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let processes = scenario.robots.len() + 1;
    // A paced run waits most of every tick: auto blocks then, instead of spinning through it.
    let wait = match (args.wait, args.realtime) {
        (WaitPolicy::Auto, Some(_)) => WaitMode::Block,
        (policy, _) => policy.resolve(processes, cores),
    };
    let cpu = match Placement::of(wait, processes) {
        Placement::OneCore => Some(current_cpu()),
        Placement::Spread => None,
    };
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .context("cannot find the orchestrator's own path")?
            .parent()
            .expect("an executable lives in a directory")
            .to_path_buf(),
    };
    ensure_binaries(&bin_dir)?;

    let names = ServiceNames::new(&args.sim);
    let ids: Vec<u32> = scenario.robots.iter().map(|r| r.id).collect();
    let mut bus = match SimBus::create(&names, &ids) {
        Ok(b) => b,
        Err(e @ SimBusError::InUse { .. }) => {
            return Ok(SpawnOutcome {
                code: exit_codes::SIM_NAME_IN_USE,
                summary: None,
                message: format!("error: {e}"),
            })
        }
        Err(e) => return Err(e.into()),
    };

    let out = OutDir::create(&args.out)?;
    out.write_scenario(&scenario)?;
    // The logs exist (header only) from the start: a plant that dies before it opens them
    // still leaves logs that parse. The plant writes them anew.
    out.run_log(!scenario.link.is_perfect())?.finish()?;
    let plant_toml = out.dir.join("plant.toml");
    std::fs::write(&plant_toml, toml_of(&scenario.plant_config())?)
        .with_context(|| format!("cannot write {}", plant_toml.display()))?;

    let interrupts = crate::interrupt::Interrupts::start();

    let log = out.trajectory();
    let plant_cmd = {
        let mut c = Command::new(bin_dir.join("plant"));
        c.arg("--sim")
            .arg(&args.sim)
            .arg("--config")
            .arg(&plant_toml)
            .arg("--log")
            .arg(&log)
            .arg("--wait")
            .arg(wait.to_string())
            .arg("--tick-timeout")
            .arg(args.tick_timeout.to_string());
        let startup = match (args.startup_timeout, externals.any()) {
            (Some(s), _) => Some(s),
            (None, true) => Some(86_400.0),
            (None, false) => None,
        };
        if let Some(s) = startup {
            c.arg("--startup-timeout").arg(s.to_string());
        }
        if args.realtime.is_some() {
            c.arg("--paced");
        }
        if !scenario.link.is_perfect() {
            c.arg("--link-log").arg(out.link());
        }
        if let Some(b) = &args.bench_out {
            c.arg("--bench-out")
                .arg(b)
                .arg("--warmup")
                .arg(args.warmup.to_string());
        }
        c
    };
    let launcher = Launcher {
        bin_dir,
        sim: args.sim.clone(),
        scenario: out.scenario(),
        wait,
        cpu,
    };

    let mut plant = None;
    if externals.plant {
        println!("start the plant yourself:\n  {}", shell_line(&plant_cmd));
    } else {
        plant = Some(ChildProcess::spawn(Role::Plant, plant_cmd, cpu)?);
    }
    let mut agents = Vec::new();
    for &id in &ids {
        if externals.robots.contains(&id) {
            println!(
                "start robot {id} yourself:\n  {}",
                shell_line(&launcher.agent(id, None))
            );
        } else {
            agents.push(ChildProcess::spawn(
                Role::Robot(id),
                launcher.agent(id, None),
                cpu,
            )?);
        }
    }
    if !args.quiet {
        eprintln!(
            "orchestrator: simulation `{}`: {} robots ({} wait{}), plant pid {}, log {}",
            args.sim,
            ids.len(),
            wait,
            cpu.map_or(String::new(), |c| format!(", all on CPU {c}")),
            plant
                .as_ref()
                .map_or("external".to_string(), |p| p.pid().to_string()),
            log.display()
        );
    }

    let mut watch = Watch::new(&mut bus, &scenario, &launcher, &interrupts, &log, args);
    let (code, message) = watch.run(plant.as_mut(), &mut agents);
    drop(watch);

    // Every child reaped; then clean what killed ones left, before our services go.
    for a in &mut agents {
        a.shutdown(GRACE);
    }
    if let Some(p) = plant.as_mut() {
        p.shutdown(GRACE);
    }
    bus.cleanup_dead();
    drop(bus);

    let summary = summarize(&log, &scenario.name);
    if let Some(s) = &summary {
        out.write_summary(s)?;
    }
    Ok(SpawnOutcome {
        code,
        summary,
        message,
    })
}

/// Makes sure `plant` and `agent` are in `bin_dir`. Under `cargo run -p orchestrator` (which
/// builds only this package) missing ones are built with the same cargo and profile first.
fn ensure_binaries(bin_dir: &Path) -> anyhow::Result<()> {
    let missing: Vec<&str> = ["plant", "agent"]
        .into_iter()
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
    cmd.args(["build", "-p", "plant-process", "-p", "agent-runtime"]);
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
    eprintln!("orchestrator: {hint}; building them: {}", shell_line(&cmd));
    let status = cmd.status().context("cannot run cargo")?;
    if !status.success() || !bin_dir.join("plant").exists() || !bin_dir.join("agent").exists() {
        anyhow::bail!(hint);
    }
    Ok(())
}

/// A positive, finite number of seconds, at most a day.
fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 86_400.0 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds in (0, 86400]")),
    }
}

fn bad_input(msg: String) -> anyhow::Error {
    anyhow::Error::new(BadInput(scenario::ScenarioFileError {
        origin: "command line".into(),
        problem: scenario::ScenarioError::Syntax(msg),
    }))
}

fn toml_of(c: &plant::PlantConfig) -> anyhow::Result<String> {
    Ok(format!(
        "# The plant's view of the run (physics only), derived from scenario.toml.\n{}",
        toml::to_string(c).context("cannot serialize the plant configuration")?
    ))
}

fn shell_line(c: &Command) -> String {
    let mut parts = vec![c.get_program().to_string_lossy().into_owned()];
    parts.extend(c.get_args().map(|a| a.to_string_lossy().into_owned()));
    parts.join(" ")
}

/// The summary of a (possibly partial) log.
fn summarize(log: &Path, name: &str) -> Option<crate::summary::Summary> {
    let text = std::fs::read_to_string(log).ok()?;
    let rows = lockstep::log::parse_trajectory(&text).ok()?;
    let mut b = SummaryBuilder::default();
    rows.iter().for_each(|r| b.push(r));
    Some(b.finish(name))
}

/// Processes the user starts by hand.
struct Externals {
    plant: bool,
    robots: Vec<u32>,
}

impl Externals {
    fn parse(flags: &[String], scenario: &scenario::Scenario) -> anyhow::Result<Self> {
        let mut e = Externals {
            plant: false,
            robots: Vec::new(),
        };
        for f in flags {
            if f == "plant" {
                e.plant = true;
                continue;
            }
            match f.parse::<u32>() {
                Ok(id) if scenario.robot(id).is_some() => e.robots.push(id),
                _ => {
                    let ids: Vec<String> =
                        scenario.robots.iter().map(|r| r.id.to_string()).collect();
                    return Err(bad_input(format!(
                        "--external {f}: not `plant` nor a robot id (robots: {})",
                        ids.join(", ")
                    )));
                }
            }
        }
        Ok(e)
    }

    fn any(&self) -> bool {
        self.plant || !self.robots.is_empty()
    }
}
