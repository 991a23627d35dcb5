//! `orchestrator spawn`: the multi-process co-simulation in lockstep over iceoryx2.
//!
//! The orchestrator creates every service, starts the plant and one agent per robot, watches
//! them (see [`crate::cosim::watch`]), and turns every way a run can end into one message and one exit
//! code. It is never on the per-tick path: the plant and the agents run the lockstep between
//! themselves.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use bus_types::codes::OrchestratorExit;
use bus_types::text::count;
use bus_types::time::parse_seconds;
use bus_types::wait::{Placement, WaitPolicy};
use bus_types::{Capacity, ServiceNames, WaitMode, MAX_ROBOTS};

use crate::cosim::children::{current_cpu, find_program, ChildProcess, Role};
use crate::cosim::launcher::{ensure_binaries, shell_line, Launcher};
use crate::cosim::remote::{BridgePlan, Hosts};
use crate::cosim::simbus::{SimBus, SimBusError};
use crate::cosim::watch::{Watch, GRACE};
use crate::run_config::RemoteSpec;
use crate::run_config::{own_bin_dir, Externals, RunConfig, SpawnConfig};
use crate::setup::{BadInput, LogFlags, OutDir, ScenarioFlags};
use crate::summary::SummaryBuilder;

/// Flags of `spawn`.
#[derive(Clone, Debug, clap::Args)]
pub struct SpawnArgs {
    /// Scenario and overrides.
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// The logs' format and ticks.
    #[command(flatten)]
    pub log: LogFlags,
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
    /// Seconds a robot may take to answer one tick before the run is stopped (0.001 to 86400).
    #[arg(long, value_name = "SECS", default_value = "2", value_parser = parse_seconds)]
    pub tick_timeout: Duration,
    /// Seconds every robot's agent may take to come up (its hello) before tick 0; a hang before
    /// the first tick is named after this (0.001 to 86400) [default: 30, or 0.5 per agent
    /// process and 0.01 per robot when that is more, or a day with --external].
    #[arg(long, value_name = "SECS", value_parser = parse_seconds)]
    pub startup_timeout: Option<Duration>,
    /// Do not start this process (`plant` or a robot id): print its command line and wait for
    /// it to be started by hand (say, under a debugger). Repeatable.
    #[arg(long, value_name = "plant|ID")]
    pub external: Vec<String>,
    /// Pace the ticks to wall-clock time: simulated seconds per wall second (1.0 = real time),
    /// from 0.001 to 1000.
    #[arg(long, value_name = "FACTOR", value_parser = crate::progress::parse_factor)]
    pub realtime: Option<f64>,
    /// Also draw the figures into DIR/plots/ (as `orchestrator plot DIR`).
    #[arg(long)]
    pub plot: bool,
    /// Also show the run live in a browser: starts `orchestrator view --sim NAME --out DIR`
    /// beside the run and prints its URL (a read-only observer: the run is the same without it).
    #[arg(long)]
    pub view: bool,
    /// With --view: the address the view serves on (port 0: any free port).
    #[arg(
        long,
        value_name = "ADDR",
        default_value = "127.0.0.1:0",
        requires = "view"
    )]
    pub view_listen: std::net::SocketAddr,
    /// Directory holding the `plant` and `agent` binaries [default: the orchestrator's own].
    #[arg(long, value_name = "DIR", env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Run robot ID's agent on host HOST, whose `formation-host serve --name HOST` daemon
    /// starts it there; the plant stays here (docs/hosts.md). Repeatable.
    #[arg(long, value_name = "ID@HOST")]
    pub remote: Vec<String>,
    /// A zenoh configuration file for the link to the other hosts (its endpoints, all tls/ or quic/,
    /// scouting, buffers); the bridges set the pairing's TLS certificates over it [default:
    /// connect to --zenoh-connect, no scouting].
    #[arg(
        long,
        value_name = "FILE",
        requires = "remote",
        conflicts_with = "zenoh_connect"
    )]
    pub zenoh_config: Option<PathBuf>,
    /// The zenoh endpoint of the other hosts' daemons, without --zenoh-config
    /// [default: tls/127.0.0.1:7447]; the pairing with each host comes from FORMATION_PAIRINGS
    /// or the user's config directory (`formation-host pair`, docs/hosts.md "Pairing two hosts").
    #[arg(long, value_name = "ENDPOINT", requires = "remote")]
    pub zenoh_connect: Option<String>,
    /// Threads the plant spreads a run of 256 robots or more over (checking, measuring and
    /// integrating the robots, formatting the logs), with the same logs for any number; 0: one
    /// per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub threads: u16,
    /// Robots whose controllers one agent process runs: the scenario's robots that run the
    /// built-in agent, in id order, K to a process (1 to 10,000; robots of their own agent
    /// program, on other hosts or started by hand run alone, and so does a joiner). Each robot
    /// keeps its own controller, state, link and share; the lockstep counts robots.
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=MAX_ROBOTS as i64))]
    pub robots_per_agent: u32,
    /// Robots the simulation holds, joins included: robot ids 0 to N-1, from 1 to 10,000; it
    /// sizes the bus (each measurement frame has N entries) [default: the scenario's highest id
    /// plus an eighth more for joins (at least 8), at least 64].
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=MAX_ROBOTS as i64))]
    pub max_robots: Option<u32>,
    /// Joiners in processes of their own (`add-follower` without `--into-group`) the
    /// simulation has room for at once, beside its agent processes at the start (0 to 10,000);
    /// a join past it is refused. Each costs every robot's share ports about 2.4 KB [default:
    /// 64, at most the ids --max-robots leaves for joins].
    #[arg(long, value_name = "N", default_value_t = crate::run_config::JOIN_PROCESSES,
          value_parser = clap::value_parser!(u32).range(0..=MAX_ROBOTS as i64))]
    pub join_processes: u32,
    /// Say more: the wait mode `auto` resolved to (`spin-nap:2000`) and the CPU the processes
    /// share, and every process stopped on the way out of a failed start.
    #[arg(long, short = 'v')]
    pub verbose: bool,
}

impl SpawnArgs {
    /// The co-simulation these flags describe, validated.
    pub fn config(&self) -> anyhow::Result<SpawnConfig> {
        let scenario = self.scenario.resolve()?;
        let robots = match self.max_robots {
            Some(n) => n,
            None => crate::run_config::default_capacity(&scenario).robots,
        };
        self.scenario
            .check_bus_limit(&scenario, Capacity::one_process_per_robot(robots))?;
        let externals = Externals::parse(&self.external, &scenario)?;
        let ids: Vec<u32> = scenario.robots.iter().map(|r| r.id).collect();
        let mut remote = RemoteSpec::parse(&self.remote, &ids)?;
        remote.zenoh_config = self.zenoh_config.clone();
        remote.zenoh_connect = self.zenoh_connect.clone();
        if let Some(id) = externals
            .robots
            .iter()
            .find(|id| remote.host_of(**id).is_some())
        {
            return Err(
                BadInput::flag(format!("robot {id} is both --external and --remote")).into(),
            );
        }
        crate::run_config::check_groups_stay_whole(&scenario, &externals, &remote)?;
        check_agents_where_they_run(&scenario, &remote)?;
        let bin_dir = match &self.bin_dir {
            Some(d) => d.clone(),
            None => own_bin_dir()?,
        };
        let mut run = RunConfig::new(scenario, self.out.clone());
        run.realtime = self.realtime;
        run.log = self.log.options();
        Ok(SpawnConfig {
            wait: self.wait,
            tick_timeout: self.tick_timeout,
            startup_timeout: self.startup_timeout,
            externals,
            view: self.view.then_some(self.view_listen),
            remote,
            verbose: self.verbose,
            robots_per_agent: self.robots_per_agent,
            plant_threads: self.threads,
            ..SpawnConfig::new(run, self.sim.clone(), bin_dir)
        }
        .with_max_robots(robots, self.join_processes))
    }
}

/// A robot's own agent is started by a command line here and by a program's name on another
/// host (whose daemon runs only the programs it declares): each robot has what its place needs.
fn check_agents_where_they_run(
    scenario: &scenario::Scenario,
    remote: &RemoteSpec,
) -> Result<(), BadInput> {
    for r in &scenario.robots {
        let Some(a) = &r.agent else { continue };
        match remote.host_of(r.id) {
            Some(host) if a.program.is_none() => {
                return Err(BadInput::flag(format!(
                    "--remote {id}@{host}: robot {id}'s agent is a command line, and no host runs a command line sent over the network; name one of the programs host {host} declares (`formation-host serve --agent NAME=PROGRAM`) with `agent = {{ program = \"NAME\" }}` in the scenario",
                    id = r.id
                )))
            }
            None if a.command.is_empty() => {
                return Err(BadInput::flag(format!(
                    "robot {id}'s agent names only `program = {:?}`, a program of another host: run it there with --remote {id}@HOST, or give it `command = [...]` to run here",
                    a.program.as_deref().unwrap_or_default(),
                    id = r.id
                )))
            }
            _ => {}
        }
    }
    Ok(())
}

/// How a co-simulation ended.
pub struct SpawnOutcome {
    /// Exit code for the orchestrator.
    pub code: OrchestratorExit,
    /// The summary of what was logged, if the log could be read.
    pub summary: Option<crate::summary::Summary>,
    /// What to tell the user.
    pub message: String,
}

/// Runs the co-simulation.
pub fn run(config: &SpawnConfig) -> anyhow::Result<SpawnOutcome> {
    let scenario = &config.run.scenario;
    // Checked with the file's name by `SpawnArgs::config`; again for a config built otherwise.
    let capacity = config.capacity.check().map_err(BadInput::flag)?;
    if let Some(r) = scenario.robots.iter().find(|r| !capacity.holds(r.id)) {
        return Err(BadInput::flag(format!(
            "robot id {} is above the bus limit: this co-simulation holds robot ids 0 to {} (--max-robots {})",
            r.id,
            capacity.robots - 1,
            capacity.robots
        ))
        .into());
    }
    let externals = &config.externals;
    crate::run_config::check_groups_stay_whole(scenario, externals, &config.remote)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let remote = &config.remote;
    let groups = config.groups();
    let here = groups
        .iter()
        .filter(|g| remote.host_of(g[0]).is_none())
        .count();
    // Each bridge is one more process here.
    let processes = here + 1 + remote.hosts.len();
    // A paced run waits most of every tick: auto blocks then, instead of spinning through it.
    let wait = match (config.wait, config.run.realtime) {
        (WaitPolicy::Auto, Some(_)) => WaitMode::Block,
        (policy, _) => policy.resolve(processes, cores),
    };
    let cpu = match Placement::of(wait, processes) {
        Placement::OneCore => Some(current_cpu()),
        Placement::Spread => None,
    };
    ensure_binaries(&config.bin_dir, remote.any())?;

    let names = ServiceNames::new(&config.sim);
    let ids: Vec<u32> = scenario.robots.iter().map(|r| r.id).collect();
    let largest_group = groups
        .iter()
        .filter(|g| remote.host_of(g[0]).is_none())
        .map(Vec::len)
        .max()
        .unwrap_or(0);
    crate::cosim::open_files::make_room(crate::cosim::open_files::RunShape {
        robots: ids.len(),
        processes,
        largest_group,
        elsewhere: ids
            .iter()
            .filter(|id| remote.host_of(**id).is_some() || externals.robots.contains(id))
            .count(),
    })
    .map_err(BadInput::flag)?;
    // Every robot's share services exist before its agent and its followers' agents start.
    // Those of robots started elsewhere (other hosts, by hand) and of their leaders are made
    // now; the others each just before its agent process starts, and the orchestrator lets go
    // of them once their agents hold them ([`SimBus::release_held_shares`]).
    let leader_of: std::collections::HashMap<u32, u32> = scenario
        .robots
        .iter()
        .filter_map(|r| r.leader.map(|l| (r.id, l)))
        .collect();
    let mut made = std::collections::HashSet::new();
    let mut not_made = |robots: &mut dyn Iterator<Item = u32>| -> Vec<u32> {
        robots
            .flat_map(|id| [Some(id), leader_of.get(&id).copied()])
            .flatten()
            .filter(|id| made.insert(*id))
            .collect()
    };
    let first_shares = not_made(
        &mut ids
            .iter()
            .copied()
            .filter(|id| remote.host_of(*id).is_some() || externals.robots.contains(id)),
    );
    let mut bus = match SimBus::create(&names, capacity, &first_shares) {
        Ok(b) => b,
        Err(e @ SimBusError::InUse { .. }) => {
            return Ok(SpawnOutcome {
                code: OrchestratorExit::SimNameInUse,
                summary: None,
                message: format!("error: {e}"),
            })
        }
        Err(e) => return Err(e.into()),
    };
    // A robot started by hand may be started again: its shares stay the orchestrator's too.
    for &id in &externals.robots {
        bus.keep_share(id);
    }

    let out = OutDir::create(&config.run.out)?;
    out.write_scenario(scenario)?;
    // The logs exist (header only) from the start: a plant that dies before it opens them
    // still leaves logs that parse. The plant writes them anew.
    out.logs(
        !scenario.link.is_perfect(),
        scenario.may_warn(),
        config.run.log,
    )?
    .finish()?;
    // The plant writes summary.json from every tick; one older than this run (an earlier
    // run's, left when this plant is killed before it writes its own) is not taken for it.
    let started = std::time::SystemTime::now();
    let plant_toml = out.plant_config();
    std::fs::write(&plant_toml, toml_of(&scenario.plant_config())?)
        .with_context(|| format!("cannot write {}", plant_toml.display()))?;

    let interrupts = crate::interrupt::Interrupts::start();

    let log = match config.run.log.format {
        lockstep::log::LogFormat::Csv => out.trajectory(),
        lockstep::log::LogFormat::Parquet => lockstep::log::parquet_dir(&out.trajectory()),
    };
    let launcher = Launcher::new(config, &out, wait, cpu);
    let plant_cmd = launcher.plant(config, &out);
    crate::cosim::children::set_verbose(config.verbose);
    // Every program this host starts is found before anything starts: a typo in an agent's
    // command is its cause alone, not the last of a run's cleanup (the scenario's bad input).
    let here_ids = ids
        .iter()
        .filter(|id| remote.host_of(**id).is_none() && !externals.robots.contains(id));
    for &id in here_ids {
        if let Err(why) = find_program(&launcher.agent(id, None, None)) {
            bus.cleanup_dead();
            return Err(BadInput(scenario::ScenarioFileError {
                origin: Role::Robot(id).process(),
                problem: scenario::ScenarioError::Syntax(why),
            })
            .into());
        }
    }

    // The view opens the measurements the bus just created; it is no part of the lockstep,
    // and nothing watches it: if it dies, the run goes on.
    let mut view = match config.view {
        Some(addr) => Some(start_view(
            &config.sim,
            &config.run.out,
            addr,
            config.quiet,
        )?),
        None => None,
    };

    // The other hosts first: they must run their robots' agents before the plant waits for
    // every hello, and a host that cannot is reported before anything starts here.
    let mut agents = Vec::new();
    let mut hosts = Hosts::default();
    if remote.any() {
        let plan = BridgePlan {
            bin_dir: &config.bin_dir,
            sim: &config.sim,
            scenario: &out.scenario(),
            wait,
            startup_timeout: config.startup_timeout.unwrap_or(Duration::from_secs(30)),
            quiet: config.quiet,
            max_robots: capacity.robots,
        };
        match Hosts::start(remote, &plan, &mut agents) {
            Ok(h) => hosts = h,
            Err(e) => {
                drop(agents);
                bus.cleanup_dead();
                return Ok(SpawnOutcome {
                    code: OrchestratorExit::RunFailed,
                    summary: None,
                    message: format!("error: {e:#}"),
                });
            }
        }
    }

    let mut plant = None;
    if externals.plant {
        println!("start the plant yourself:\n  {}", shell_line(&plant_cmd));
    } else {
        plant = Some(ChildProcess::spawn(Role::Plant, plant_cmd, cpu)?);
    }
    // The plant's first status before this host's agents start: it cannot finish (or fail) a
    // tick before they are up, so its status port is read while it runs and its last word
    // reaches the watch below however late that begins.
    let first_status = plant.as_mut().and_then(|p| {
        let limit = config
            .plant_startup_timeout()
            .unwrap_or(Duration::from_secs(30));
        bus.first_status(limit, || p.poll().is_none() && interrupts.count() == 0)
    });
    let share_wait = config
        .plant_startup_timeout()
        .unwrap_or(Duration::from_secs(30));
    for group in &groups {
        let id = group[0];
        if remote.host_of(id).is_some() {
            continue;
        }
        // Interrupted while starting: the watch below ends the run as interrupted.
        if interrupts.count() > 0 {
            break;
        }
        // A plant that gave up (no hello within its start-up timeout, while a thousand agents
        // were still being started) ends the start: the run loop below reports it and stops
        // the agents started so far.
        if plant.as_mut().is_some_and(|p| p.poll().is_some()) {
            break;
        }
        if externals.robots.contains(&id) {
            println!(
                "start robot {id} yourself:\n  {}",
                shell_line(&launcher.agent(id, None, None))
            );
        } else {
            let cmd = match group.len() {
                1 => launcher.agent(id, None, None),
                _ => launcher.group(group),
            };
            let shares = not_made(&mut group.iter().copied());
            // Waiting for room ends with the run: an interrupt, the plant or an agent gone (the
            // watch below says which).
            let made = bus.add_shares_with_room(&shares, share_wait, || {
                plant.as_mut().is_none_or(|p| p.poll().is_none())
                    && interrupts.count() == 0
                    && agents.iter_mut().all(|a| a.poll().is_none())
            });
            let started = match made {
                Ok(false) => break,
                Ok(true) => ChildProcess::spawn_group(group, cmd, cpu),
                Err(e) => Err(e.into()),
            };
            match started {
                Ok(a) => agents.push(a),
                // Its shares could not be made, or its program, found above, is gone now: what
                // started is stopped without a word, so that the cause is the message.
                Err(e) => {
                    for a in &mut agents {
                        a.shutdown(GRACE);
                    }
                    if let Some(p) = plant.as_mut() {
                        p.shutdown(GRACE);
                    }
                    bus.cleanup_dead();
                    return Err(e);
                }
            }
        }
    }
    if !config.quiet {
        // The wait as README names it (`auto`); what it resolved to only with --verbose.
        let how = match config.wait {
            WaitPolicy::Auto => "auto".to_string(),
            WaitPolicy::Fixed(m) => m.to_string(),
        };
        let detail = if config.verbose {
            let resolved = match config.wait {
                WaitPolicy::Auto => format!(": {wait}"),
                WaitPolicy::Fixed(_) => String::new(),
            };
            format!(
                "{resolved}{}",
                cpu.map_or(String::new(), |c| format!(", all on CPU {c}"))
            )
        } else {
            String::new()
        };
        eprintln!(
            "orchestrator: simulation `{}`: {} ({how} wait{detail}), plant pid {}, log {}",
            config.sim,
            match groups.len() == ids.len() {
                true => count(ids.len(), "robot"),
                false => format!(
                    "{} in {}",
                    count(ids.len(), "robot"),
                    count(groups.len(), "agent process")
                ),
            },
            plant
                .as_ref()
                .map_or("external".to_string(), |p| p.pid().to_string()),
            log.display()
        );
    }

    let mut watch = Watch::new(&mut bus, config, &launcher, &interrupts, &log, &mut hosts)
        .with_first_status(first_status);
    let (code, message) = watch.run(plant.as_mut(), &mut agents);
    drop(watch);

    // Every child reaped (a Ctrl-C now skips the grace); then clean what killed ones left,
    // before our services go.
    let seen = interrupts.count();
    let again = || interrupts.count() > seen;
    // The other hosts first: each stops what is left of its agents and reports their ends, so
    // that the remote handles below wait for nothing (even when a host no longer answers).
    hosts.shutdown_unless(GRACE, again);
    for a in &mut agents {
        a.shutdown_unless(GRACE, again);
    }
    if let Some(p) = plant.as_mut() {
        p.shutdown_unless(GRACE, again);
    }
    if let Some(v) = view.as_mut() {
        v.shutdown_unless(GRACE, again);
    }
    drop(agents);
    bus.cleanup_dead();
    drop(bus);

    // A run that failed or was interrupted: every log cut back to the last tick all of them
    // hold whole, now that no process writes them (a plant started by hand may still: its logs
    // are only read).
    let message = match code {
        OrchestratorExit::Ok => message,
        _ if plant.is_none() => format!("{message}; {}", crate::repair::as_it_is(&out.dir)),
        _ => format!("{message}; {}", crate::repair::keep_whole_ticks(&out.dir)),
    };
    // The plant's summary, of every tick, if it wrote one (it does once its logs are written
    // out); else, after a plant killed, of the logged ticks.
    // The plant's file is kept as written: read back, its numbers are only for the table (a
    // float read by serde_json may differ from the written one in its last bit).
    let (summary, from_plant) = match plant_summary(&out, &scenario.name, started) {
        Some(s) => (Some(s), true),
        None => (summarize(&out.dir, &scenario.name), false),
    };
    let mut message = message;
    if let Some(s) = summary.as_ref().filter(|_| !from_plant) {
        match out.write_summary(s) {
            Ok(()) => {}
            Err(e) if code == OrchestratorExit::Ok => return Err(e),
            // The run's own failure comes first (a full disk fails both).
            Err(e) => message = format!("{message}; {e:#}"),
        }
    }
    Ok(SpawnOutcome {
        code,
        summary,
        message,
    })
}

/// `orchestrator view --sim SIM --out OUT --listen ADDR`, this binary, as a child; it prints
/// its URL (unless `quiet`).
fn start_view(
    sim: &str,
    out: &Path,
    addr: std::net::SocketAddr,
    quiet: bool,
) -> anyhow::Result<ChildProcess> {
    let exe = std::env::current_exe().context("cannot find the orchestrator's own binary")?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("view")
        .arg("--sim")
        .arg(sim)
        .arg("--out")
        .arg(out)
        .arg("--listen")
        .arg(addr.to_string());
    if quiet {
        cmd.stdout(std::process::Stdio::null());
    }
    ChildProcess::spawn(Role::View, cmd, None)
}

fn toml_of(c: &plant::PlantConfig) -> anyhow::Result<String> {
    Ok(format!(
        "# The plant's view of the run (physics only), derived from scenario.toml.\n{}",
        toml::to_string(c).context("cannot serialize the plant configuration")?
    ))
}

/// The summary the plant wrote into `summary.json`, if it is this scenario's and was written
/// since `started` (the file's modification time).
fn plant_summary(
    out: &OutDir,
    name: &str,
    started: std::time::SystemTime,
) -> Option<crate::summary::Summary> {
    let written = std::fs::metadata(out.summary()).ok()?.modified().ok()?;
    if written < started {
        return None;
    }
    let text = std::fs::read_to_string(out.summary()).ok()?;
    let s: crate::summary::Summary = serde_json::from_str(&text).ok()?;
    (s.scenario == name).then_some(s)
}

/// The summary of a (possibly partial) log in `dir`.
fn summarize(dir: &Path, name: &str) -> Option<crate::summary::Summary> {
    let rows = lockstep::log::read_trajectory(dir).ok()?;
    let mut b = SummaryBuilder::default();
    rows.iter().for_each(|r| b.push(r));
    Some(b.finish(name))
}
