//! The typed configuration of a run, validated once from the flags before anything starts:
//! [`RunConfig`] for every run, [`SpawnConfig`] for a co-simulation. `simulate`, `spawn`,
//! `bench` and `report` all build one of these; nothing downstream re-reads a flag.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use bus_types::wait::WaitPolicy;
use scenario::Scenario;

use crate::setup::BadInput;

/// One run: the resolved scenario and where its outputs go.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The scenario, validated, every override applied.
    pub scenario: Scenario,
    /// Output directory.
    pub out: PathBuf,
    /// Simulated seconds per wall second, if paced.
    pub realtime: Option<f64>,
    /// The logs' format and which ticks they keep.
    pub log: lockstep::log::LogOptions,
}

impl RunConfig {
    /// An unpaced run of `scenario` into `out`.
    pub fn new(scenario: Scenario, out: PathBuf) -> Self {
        Self {
            scenario,
            out,
            realtime: None,
            log: lockstep::log::LogOptions::default(),
        }
    }
}

/// Where `bench` wants the plant's timing figures.
#[derive(Clone, Debug)]
pub struct BenchOutput {
    /// The JSON report the plant writes.
    pub report: PathBuf,
    /// Ticks before timing starts.
    pub warmup: u64,
}

/// Processes the user starts by hand (`--external`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Externals {
    /// The plant.
    pub plant: bool,
    /// These robots' agents.
    pub robots: Vec<u32>,
}

impl Externals {
    /// The `--external` values: `plant` or robot ids of `scenario`.
    pub fn parse(flags: &[String], scenario: &Scenario) -> Result<Self, BadInput> {
        let mut e = Externals::default();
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
                    return Err(BadInput::flag(format!(
                        "--external {f}: not `plant` nor a robot id (robots: {})",
                        ids.join(", ")
                    )));
                }
            }
        }
        Ok(e)
    }

    /// Whether anything is started by hand.
    pub fn any(&self) -> bool {
        self.plant || !self.robots.is_empty()
    }
}

/// A co-simulation: the run, and how its processes are started and watched.
#[derive(Clone, Debug)]
pub struct SpawnConfig {
    /// The run.
    pub run: RunConfig,
    /// Simulation name (the bus namespace).
    pub sim: String,
    /// How the processes wait.
    pub wait: WaitPolicy,
    /// Longest wait for one robot's command of a tick.
    pub tick_timeout: Duration,
    /// Longest wait for every agent's hello before tick 0 (`None`: the plant's default, 30 s,
    /// or a day when a process is started by hand).
    pub startup_timeout: Option<Duration>,
    /// Processes started by hand.
    pub externals: Externals,
    /// Where the `plant` and `agent` binaries are.
    pub bin_dir: PathBuf,
    /// Timing for `bench`.
    pub bench: Option<BenchOutput>,
    /// Print nothing but errors while running.
    pub quiet: bool,
    /// Say more (`spawn --verbose`): the resolved wait mode, the processes stopped on the way
    /// out of a failed start.
    pub verbose: bool,
    /// Start the live view (`orchestrator view --sim`) beside the run, serving on this address.
    pub view: Option<std::net::SocketAddr>,
    /// The robots whose agents run on other hosts.
    pub remote: RemoteSpec,
    /// What the bus holds: robot ids and agent processes (`spawn --max-robots`, and
    /// `--robots-per-agent` for the processes).
    pub capacity: bus_types::Capacity,
    /// Robots one built-in agent process runs (`spawn --robots-per-agent`).
    pub robots_per_agent: u32,
    /// The plant's threads (`spawn --threads`; 0: one per core).
    pub plant_threads: u16,
}

/// The bus of a run that does not say (`spawn` without `--max-robots`): robot ids up to the
/// scenario's highest plus room for joins (an eighth more, at least 8), at least
/// [`DEFAULT_ROBOTS`](bus_types::services::DEFAULT_ROBOTS) and at most
/// [`MAX_ROBOTS`](bus_types::MAX_ROBOTS); one agent process per robot.
pub fn default_capacity(scenario: &scenario::Scenario) -> bus_types::Capacity {
    let held = scenario.robots.iter().map(|r| r.id + 1).max().unwrap_or(0);
    let room = (held / 8).max(8);
    let robots = (held + room)
        .max(bus_types::services::DEFAULT_ROBOTS)
        .min(bus_types::MAX_ROBOTS as u32);
    bus_types::Capacity::one_process_per_robot(robots)
}

impl SpawnConfig {
    /// A co-simulation of `run` with the defaults of `spawn`'s flags, its processes in
    /// `bin_dir`.
    pub fn new(run: RunConfig, sim: String, bin_dir: PathBuf) -> Self {
        Self {
            sim,
            wait: WaitPolicy::Auto,
            tick_timeout: Duration::from_secs(2),
            startup_timeout: None,
            externals: Externals::default(),
            bin_dir,
            bench: None,
            quiet: false,
            verbose: false,
            view: None,
            remote: RemoteSpec::default(),
            capacity: default_capacity(&run.scenario),
            robots_per_agent: 1,
            plant_threads: 0,
            run,
        }
    }

    /// The same run on a bus of `robots` robot ids, with room for the agent processes of its
    /// groups ([`SpawnConfig::groups`]) and for `join_processes` joiners in processes of their
    /// own at once (no more than the ids leave room for).
    ///
    /// Each process the bus admits costs every robot's share publisher and notifier a slot of
    /// about 1.2 KB (iceoryx2's connection tables): a room for one process per free id made a
    /// 700-robot group of a 4,900-robot run hold 1.15 GB of heap (BENCHMARKS.md).
    pub fn with_max_robots(mut self, robots: u32, join_processes: u32) -> Self {
        let processes = self.groups().len() as u32;
        let joins = robots
            .saturating_sub(self.run.scenario.robots.len() as u32)
            .min(join_processes);
        self.capacity = bus_types::Capacity {
            robots,
            agents: (processes + joins).clamp(1, robots.max(1)),
        };
        self
    }

    /// The scenario's robots, each list one agent process: each of the scenario's named groups
    /// (`[[groups]]`, its robots in id order); then the robots that run the built-in agent here
    /// (not on another host, not started by hand, no agent program of their own) in id order,
    /// [`robots_per_agent`](Self::robots_per_agent) to a process; every other robot alone. In
    /// the order of their first robots.
    pub fn groups(&self) -> Vec<Vec<u32>> {
        let scenario = &self.run.scenario;
        let mut groups: Vec<Vec<u32>> = scenario
            .groups
            .iter()
            .map(|g| {
                let mut ids = g.robots.clone();
                ids.sort_unstable();
                ids
            })
            .collect();
        let mut ids: Vec<u32> = scenario
            .robots
            .iter()
            .map(|r| r.id)
            .filter(|id| scenario.group_of(*id).is_none())
            .collect();
        ids.sort_unstable();
        let alone = |id: &u32| {
            self.remote.host_of(*id).is_some()
                || self.externals.robots.contains(id)
                || scenario.robot(*id).is_some_and(|r| r.agent.is_some())
        };
        let (single, built_in): (Vec<u32>, Vec<u32>) = ids.into_iter().partition(alone);
        let k = self.robots_per_agent.max(1) as usize;
        groups.extend(built_in.chunks(k).map(<[u32]>::to_vec));
        groups.extend(single.into_iter().map(|id| vec![id]));
        groups.sort_by_key(|g| g[0]);
        groups
    }

    /// The startup timeout the plant is given, if not its default (30 s): a day with
    /// `--external`, and [`STARTUP_PER_PROCESS`] for each agent process with
    /// [`STARTUP_PER_ROBOT`] for each robot, when that is more.
    pub fn plant_startup_timeout(&self) -> Option<Duration> {
        match (self.startup_timeout, self.externals.any()) {
            (Some(s), _) => Some(s),
            (None, true) => Some(Duration::from_secs_f64(bus_types::time::MAX_SECONDS)),
            (None, false) => {
                let processes = self.groups().len() as u32;
                let robots = self.run.scenario.robots.len() as u32;
                let scaled = STARTUP_PER_PROCESS * processes + STARTUP_PER_ROBOT * robots;
                (scaled > Duration::from_secs(30)).then_some(scaled)
            }
        }
    }
}

/// Joiners in processes of their own a simulation has room for at once unless it says
/// otherwise (`spawn --join-processes`).
pub const JOIN_PROCESSES: u32 = 64;

/// The start-up time allowed per agent process in a large run: each one parses the run's
/// scenario and opens its services, and the more run, the longer each start takes (1000 robots
/// one process each on this 2-core machine: 180 agents up after 30 s, 530 after 500 s).
pub const STARTUP_PER_PROCESS: Duration = Duration::from_millis(500);

/// The start-up time allowed per robot in a large run, beside [`STARTUP_PER_PROCESS`]: its
/// agent process opens the robot's share services and its leader's (a group of 1,000 took 4 to 5
/// s here; 10,000 robots in groups of 1,000 about 40 s, past the default 30 s).
pub const STARTUP_PER_ROBOT: Duration = Duration::from_millis(10);

/// A robot of a named group of the scenario that a flag would take out of it (`--remote`,
/// `--external`): a group's robots run in one process here, so the flag is refused, naming
/// the robot and its group.
pub fn check_groups_stay_whole(
    scenario: &Scenario,
    externals: &Externals,
    remote: &RemoteSpec,
) -> Result<(), BadInput> {
    let taken = scenario.robots.iter().find_map(|r| {
        let (index, g) = scenario.group_of(r.id)?;
        let flag = match remote.host_of(r.id) {
            Some(host) => format!("--remote {}@{host}", r.id),
            None if externals.robots.contains(&r.id) => format!("--external {}", r.id),
            None => return None,
        };
        Some((flag, r.id, index, g))
    });
    match taken {
        None => Ok(()),
        Some((flag, id, index, g)) => Err(BadInput::flag(format!(
            "{flag}: robot {id} is in groups[{index}] of the scenario (robots {}), whose robots run in one process here; take it out of the group to run it alone",
            g.robots
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// The directory of this executable, where `spawn` looks for `plant` and `agent` by default.
pub fn own_bin_dir() -> anyhow::Result<PathBuf> {
    use anyhow::Context as _;
    Ok(std::env::current_exe()
        .context("cannot find the orchestrator's own path")?
        .parent()
        .expect("an executable lives in a directory")
        .to_path_buf())
}

/// Which robots run on which other host, and how to reach them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RemoteSpec {
    /// Host name to the robots whose agents run there.
    pub hosts: BTreeMap<String, Vec<u32>>,
    /// A zenoh configuration file, passed to every bridge as it is.
    pub zenoh_config: Option<PathBuf>,
    /// The endpoint bridges connect to without a configuration file [default: the bridge's,
    /// tls/127.0.0.1:7447].
    pub zenoh_connect: Option<String>,
    /// The pairings directory [default: the bridge's, from FORMATION_PAIRINGS or the user's
    /// config directory].
    pub pairings: Option<PathBuf>,
}

impl RemoteSpec {
    /// The `--remote ID@HOST` values, checked against the scenario's robot ids.
    pub fn parse(flags: &[String], ids: &[u32]) -> Result<Self, BadInput> {
        let mut spec = RemoteSpec::default();
        for f in flags {
            let bad = |why: String| BadInput::flag(format!("--remote {f}: {why}"));
            let (id, host) = f
                .split_once('@')
                .ok_or_else(|| bad("not ID@HOST (say, 2@B)".into()))?;
            let id: u32 = id
                .parse()
                .map_err(|_| bad(format!("`{id}` is not a robot id")))?;
            if !ids.contains(&id) {
                let list: Vec<String> = ids.iter().map(u32::to_string).collect();
                return Err(bad(format!(
                    "robot {id} is not in the scenario (robots: {})",
                    list.join(", ")
                )));
            }
            check_host(host).map_err(bad)?;
            if let Some((h, _)) = spec.hosts.iter().find(|(_, r)| r.contains(&id)) {
                return Err(bad(format!("robot {id} runs on host {h} already")));
            }
            spec.hosts.entry(host.to_string()).or_default().push(id);
        }
        Ok(spec)
    }

    /// Whether any robot runs elsewhere.
    pub fn any(&self) -> bool {
        !self.hosts.is_empty()
    }

    /// The host robot `id` of the scenario runs on, if another.
    pub fn host_of(&self, id: u32) -> Option<&str> {
        self.hosts
            .iter()
            .find(|(_, r)| r.contains(&id))
            .map(|(h, _)| h.as_str())
    }
}

/// A host name as `formation-host` accepts it: 1 to 32 letters, digits, `-` or `_`.
pub fn check_host(host: &str) -> Result<(), String> {
    bus_types::orchestrator_to_host::check_host_name(host).map(|_| ())
}
