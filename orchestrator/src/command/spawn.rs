//! `orchestrator spawn`: the multi-process co-simulation in lockstep over iceoryx2.
//!
//! The orchestrator creates every service, starts the plant and one agent per robot, watches
//! them, and turns every way a run can end into one message and one exit code. It is never on
//! the per-tick path: the plant and the agents run the lockstep between themselves.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use bus_types::messages::{control_kind, phase};
use bus_types::wait::WaitPolicy;
use bus_types::{PlantStatus, ServiceNames, MAX_ROBOTS};

use crate::children::{describe, ChildProcess, Role};
use crate::exit_codes;
use crate::progress::{Pacing, Progress};
use crate::setup::{BadInput, OutDir, ScenarioFlags};
use crate::simbus::{SimBus, SimBusError};
use crate::summary::SummaryBuilder;

/// Flags of `spawn`.
#[derive(Clone, Debug, clap::Args)]
pub struct SpawnArgs {
    /// Scenario and overrides.
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Output directory: trajectory.csv, summary.json, scenario.toml and plant.toml.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Simulation name: the bus namespace, so that several simulations can run side by side.
    #[arg(long, value_name = "NAME", default_value = "formation")]
    pub sim: String,
    /// How processes wait for samples: block (events), spin (poll and yield), or auto (spin
    /// when every process has a core of its own, else block).
    #[arg(long, value_name = "block|spin|auto", default_value = "auto")]
    pub wait: WaitPolicy,
    /// Seconds a robot may take to answer one tick before the run is stopped.
    #[arg(long, value_name = "SECS", default_value_t = 2.0)]
    pub tick_timeout: f64,
    /// Do not start this process (`plant` or a robot id): print its command line and wait for
    /// it to be started by hand (say, under a debugger). Repeatable.
    #[arg(long, value_name = "plant|ID")]
    pub external: Vec<String>,
    /// Pace the ticks to wall-clock time: simulated seconds per wall second (1.0 = real time).
    #[arg(long, value_name = "FACTOR", value_parser = crate::progress::parse_factor)]
    pub realtime: Option<f64>,
    /// Directory holding the `plant` and `agent` binaries [default: the orchestrator's own].
    #[arg(long, value_name = "DIR", env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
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

/// How long children get to exit by themselves once told to.
const GRACE: Duration = Duration::from_secs(3);

/// Runs the co-simulation.
pub fn run(args: &SpawnArgs) -> anyhow::Result<SpawnOutcome> {
    let scenario = args.scenario.resolve()?;
    if let Some(r) = scenario.robots.iter().find(|r| r.id as usize >= MAX_ROBOTS) {
        return Err(bad_input(format!(
            "robot id {} is above the bus limit: a co-simulation holds robot ids 0 to {}",
            r.id,
            MAX_ROBOTS - 1
        )));
    }
    let externals = Externals::parse(&args.external, &scenario)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let wait = args.wait.resolve(scenario.robots.len() + 1, cores);
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .context("cannot find the orchestrator's own path")?
            .parent()
            .expect("an executable lives in a directory")
            .to_path_buf(),
    };

    let names = ServiceNames::new(&args.sim);
    let ids: Vec<u32> = scenario.robots.iter().map(|r| r.id).collect();
    let bus = match SimBus::create(&names, &ids) {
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
    let plant_toml = out.dir.join("plant.toml");
    std::fs::write(&plant_toml, toml_of(&scenario.plant_config())?)
        .with_context(|| format!("cannot write {}", plant_toml.display()))?;

    let interrupts = Arc::new(AtomicUsize::new(0));
    {
        let interrupts = interrupts.clone();
        // One handler per process; a second `run` in the same process keeps the first.
        let _ = ctrlc::set_handler(move || {
            interrupts.fetch_add(1, Ordering::SeqCst);
        });
    }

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
        if externals.any() {
            c.arg("--startup-timeout").arg("86400");
        }
        if args.realtime.is_some() {
            c.arg("--paced");
        }
        c
    };
    let agent_cmd = |id: u32| {
        let mut c = Command::new(bin_dir.join("agent"));
        c.arg("--sim")
            .arg(&args.sim)
            .arg("--scenario")
            .arg(out.scenario())
            .arg("--robot")
            .arg(id.to_string())
            .arg("--wait")
            .arg(wait.to_string());
        c
    };

    let mut plant = None;
    if externals.plant {
        println!("start the plant yourself:\n  {}", shell_line(&plant_cmd));
    } else {
        plant = Some(ChildProcess::spawn(Role::Plant, plant_cmd)?);
    }
    let mut agents = Vec::new();
    for &id in &ids {
        if externals.robots.contains(&id) {
            println!(
                "start robot {id} yourself:\n  {}",
                shell_line(&agent_cmd(id))
            );
        } else {
            agents.push(ChildProcess::spawn(Role::Robot(id), agent_cmd(id))?);
        }
    }
    eprintln!(
        "orchestrator: simulation `{}`: {} robots ({} wait), plant pid {}, log {}",
        args.sim,
        ids.len(),
        wait,
        plant
            .as_ref()
            .map_or("external".to_string(), |p| p.pid().to_string()),
        log.display()
    );

    let watch = Watch {
        bus: &bus,
        interrupts: &interrupts,
        tick_timeout: args.tick_timeout,
        log: &log,
        realtime: args.realtime,
        step: scenario.step,
        last_tick: scenario.last_tick(),
    };
    let (code, message) = watch.run(plant.as_mut(), &mut agents);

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

fn bad_input(msg: String) -> anyhow::Error {
    anyhow::Error::new(BadInput(agents::ScenarioFileError {
        origin: "command line".into(),
        problem: agents::ScenarioError::Syntax(msg),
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
    let rows = plant::log::parse_trajectory(&text).ok()?;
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
    fn parse(flags: &[String], scenario: &agents::Scenario) -> anyhow::Result<Self> {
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

/// Watches a running simulation.
struct Watch<'a> {
    bus: &'a SimBus,
    interrupts: &'a AtomicUsize,
    tick_timeout: f64,
    log: &'a Path,
    realtime: Option<f64>,
    step: f64,
    last_tick: Option<u64>,
}

/// What ended the watch.
enum Event {
    PlantExited(std::process::ExitStatus),
    TimedOut(PlantStatus),
    ChildDied(Role, u32, std::process::ExitStatus),
    Interrupted,
}

impl Watch<'_> {
    fn run(
        &self,
        mut plant: Option<&mut ChildProcess>,
        agents: &mut [ChildProcess],
    ) -> (u8, String) {
        let mut status = PlantStatus::default();
        let mut external_plant_done = false;
        let progress = Progress::new(self.last_tick, self.step);
        let mut pacing: Option<Pacing> = None;
        let mut permit = 0;
        let event = loop {
            // Pace from the first tick on (the plant holds tick 0 until every agent is ready).
            if let Some(f) = self.realtime {
                let p = *pacing.get_or_insert_with(|| Pacing::new(f, self.step));
                let now = p.permitted_tick();
                if now != permit || permit == 0 {
                    permit = now;
                    let _ = self.bus.send_control(control_kind::RUN_UNTIL, permit);
                }
            }
            progress.update(status.tick, status.active_robots as usize);
            if self.interrupts.load(Ordering::SeqCst) > 0 {
                break Event::Interrupted;
            }
            if let Some(s) = self.bus.latest_status() {
                status = s;
            }
            if status.phase == phase::TIMED_OUT {
                break Event::TimedOut(status);
            }
            if let Some(p) = plant.as_deref_mut() {
                if let Some(st) = p.poll() {
                    break Event::PlantExited(st);
                }
            } else if matches!(
                status.phase,
                phase::FINISHED | phase::STOPPED | phase::TIMED_OUT | phase::FAILED
            ) && !external_plant_done
            {
                external_plant_done = true;
            }
            // An agent exits 0 only when the plant ends the run (or it was told to stop, and
            // then the plant reports it as timed out); any other exit is a death.
            if let Some(a) = agents.iter_mut().find_map(|a| {
                let (role, pid) = (a.role, a.pid());
                a.poll()
                    .filter(|st| !st.success())
                    .map(|st| (role, pid, st))
            }) {
                break Event::ChildDied(a.0, a.1, a.2);
            }
            if external_plant_done && agents.iter_mut().all(|a| a.poll().is_some()) {
                break Event::PlantExited(success_status());
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        progress.finish();

        let where_log = format!("log kept in {}", self.log.display());
        match event {
            Event::PlantExited(st) => {
                if let Some(s) = self.bus.latest_status() {
                    status = s;
                }
                match st.code() {
                    Some(0) => {
                        for a in agents.iter_mut() {
                            if a.wait_for(GRACE).is_none() {
                                eprintln!("orchestrator: {} (pid {}) did not leave after the end; stopping it", a.role, a.pid());
                            }
                        }
                        (
                            exit_codes::OK,
                            format!(
                                "finished at tick {}; wrote {}",
                                status.tick,
                                self.log.display()
                            ),
                        )
                    }
                    Some(4) => self.timed_out(&status, agents),
                    _ => {
                        let pid = plant.as_ref().map_or(0, |p| p.pid());
                        (
                            exit_codes::RUN_FAILED,
                            format!(
                                "error: the plant (pid {pid}) {} at tick {}; the other processes were stopped; {where_log}",
                                describe(st),
                                status.tick
                            ),
                        )
                    }
                }
            }
            Event::TimedOut(status) => self.timed_out(&status, agents),
            Event::ChildDied(role, pid, st) => {
                let tick = self.stop_plant(plant, &mut status);
                (
                    exit_codes::RUN_FAILED,
                    format!(
                        "error: {role} (pid {pid}) {} at tick {tick}; the other processes were stopped; {where_log}",
                        describe(st)
                    ),
                )
            }
            Event::Interrupted => {
                eprintln!(
                    "orchestrator: interrupted; stopping the simulation (Ctrl-C again to kill it)"
                );
                let tick = self.stop_plant(plant, &mut status);
                let done = match tick {
                    0 => "before tick 0".to_string(),
                    t => format!("after tick {}", t - 1),
                };
                (exit_codes::INTERRUPTED, format!("interrupted {done}; {where_log}"))
            }
        }
    }

    fn timed_out(&self, status: &PlantStatus, agents: &[ChildProcess]) -> (u8, String) {
        let robot = status.robot;
        let pid = agents
            .iter()
            .find(|a| a.role == Role::Robot(robot))
            .map_or("external".to_string(), |a| a.pid().to_string());
        (
            exit_codes::RUN_FAILED,
            format!(
                "error: robot {robot} (pid {pid}) sent no command for tick {} within {} s; the other processes were stopped; log kept in {}",
                status.tick,
                self.tick_timeout,
                self.log.display()
            ),
        )
    }

    /// Asks the plant to stop (it flushes the log and tells the agents), waits for it, and
    /// returns the tick it stopped at. A second Ctrl-C skips the wait.
    fn stop_plant(&self, plant: Option<&mut ChildProcess>, status: &mut PlantStatus) -> u64 {
        let _ = self.bus.request_stop();
        let first = self.interrupts.load(Ordering::SeqCst);
        if let Some(p) = plant {
            let start = std::time::Instant::now();
            while p.poll().is_none() && start.elapsed() < GRACE {
                if self.interrupts.load(Ordering::SeqCst) > first.max(1) {
                    p.kill();
                    break;
                }
                if let Some(s) = self.bus.latest_status() {
                    *status = s;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            p.shutdown(Duration::ZERO);
        }
        if let Some(s) = self.bus.latest_status() {
            *status = s;
        }
        status.tick
    }
}

fn success_status() -> std::process::ExitStatus {
    use std::os::unix::process::ExitStatusExt as _;
    std::process::ExitStatus::from_raw(0)
}
