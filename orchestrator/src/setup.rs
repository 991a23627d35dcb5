//! From command-line flags to one validated, resolved scenario, before anything runs.

use std::path::{Path, PathBuf};

use bus_types::text::count;
use bus_types::Capacity;
use scenario::formation::{generate_with_law, FormationLaw, Shape};
use scenario::{Scenario, ScenarioError, ScenarioFileError};

use anyhow::Context as _;

/// Default `--spacing` of a generated formation, in m: the paper's `l_d`.
pub const DEFAULT_SPACING: f64 = 2.0;

/// The logs' flags, shared by `simulate` and `spawn`.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct LogFlags {
    /// The per-tick logs' format: csv (trajectory.csv, adaptation.csv, link.csv) or parquet
    /// (trajectory.parquet/, ... : directories of Parquet parts, the same columns).
    #[arg(long, value_name = "csv|parquet", default_value = "csv")]
    pub log_format: lockstep::log::LogFormat,
    /// Log every N-th tick only (ticks 0, N, 2N, ...); summary.json is still computed from
    /// every tick.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub log_every: u64,
}

impl LogFlags {
    /// The options these flags give.
    pub fn options(&self) -> lockstep::log::LogOptions {
        lockstep::log::LogOptions {
            format: self.log_format,
            every: self.log_every,
        }
    }
}

/// Flags that change a scenario, shared by `simulate` and `spawn`.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct ScenarioFlags {
    /// Built-in scenario name (wedge-s-curve, wedge-right-angle) or path to a scenario TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "wedge-s-curve")]
    pub scenario: String,
    /// Override the scenario's duration, in s (a whole number of steps), or `inf` to run until
    /// Ctrl-C.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// The ablation of docs/model.md §7: no RBF estimate and no robust term in the voltages.
    #[arg(long)]
    pub no_nn: bool,
    /// Keep the mass and inertia for the whole run (no load change at 5 s).
    #[arg(long)]
    pub no_load_change: bool,
    /// Number of robots: with --formation, the size of the generated formation; without it,
    /// it must match the scenario's.
    #[arg(long, value_name = "N")]
    pub robots: Option<u32>,
    /// Replace the scenario's robots by a generated formation of --robots N robots:
    /// wedge, column or tree (docs/scenario.md, "Formations of any size").
    #[arg(long, value_name = "wedge|column|tree", requires = "robots")]
    pub formation: Option<Shape>,
    /// The follower law of a generated formation: paper (the paper's law (4)-(18)) or trail
    /// (path following for long chains, docs/scenario.md "Long chains: the trail law") [default:
    /// paper].
    #[arg(long, value_name = "paper|trail", requires = "formation")]
    pub law: Option<FormationLaw>,
    /// Spacing L of a generated formation, in m [default: 2, the paper's l_d].
    #[arg(long, value_name = "L", requires = "formation")]
    pub spacing: Option<f64>,
    /// Delay of every leader-to-follower link, in ticks: a follower hears its leader's share of
    /// tick k at tick k + TICKS [default: the scenario's link.delay_ticks, 0].
    #[arg(long, value_name = "TICKS", allow_hyphen_values = true, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    pub link_delay: Option<u64>,
    /// Probability that a leader's share is lost on its way to a follower, in [0, 1]; a
    /// follower then uses the newest share it has (docs/scenario.md, "Lossy links")
    /// [default: the scenario's link.drop_probability, 0].
    #[arg(long, value_name = "PROBABILITY", value_parser = parse_probability)]
    pub link_drop: Option<f64>,
    /// Seed of the --link-drop losses [default: the scenario's link.seed, 0].
    #[arg(long, value_name = "S", value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    pub seed: Option<u64>,
}

/// A probability in [0, 1].
fn parse_probability(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        Ok(p) => Err(format!("{p} is not a probability in [0, 1]")),
        Err(e) => Err(format!("`{s}` is not a number ({e})")),
    }
}

/// A scenario error is bad input (exit code 2); this marks it in an `anyhow` chain.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct BadInput(#[from] pub ScenarioFileError);

impl BadInput {
    /// Bad input in the file at `path` (a log, a run's directory), with the message for the
    /// user: `out/trajectory.csv: line 3: ...`.
    pub fn in_file(path: &Path, message: String) -> Self {
        BadInput(ScenarioFileError {
            origin: path.display().to_string(),
            problem: ScenarioError::Syntax(message),
        })
    }

    /// A bad command-line value, with the message for the user.
    pub fn flag(message: String) -> Self {
        BadInput(ScenarioFileError {
            origin: "command line".into(),
            problem: ScenarioError::Syntax(message),
        })
    }
}

impl ScenarioFlags {
    /// Where the robots of a resolved scenario come from, for errors: the file (or built-in
    /// name), or the flags of a generated formation.
    fn robots_origin(&self) -> String {
        match (self.formation, self.robots) {
            (Some(shape), Some(n)) => format!("--robots {n} --formation {shape}"),
            _ => self.scenario.clone(),
        }
    }

    /// Refuses a scenario beyond the bus of a co-simulation of `capacity`: more robots than it
    /// holds, or a robot id from its size on; the error names the file (or the flags) the
    /// robots come from, and `--max-robots`.
    pub fn check_bus_limit(&self, s: &Scenario, capacity: Capacity) -> Result<(), BadInput> {
        let max = capacity.robots;
        let problem = if s.robots.len() > max as usize {
            ScenarioError::TooManyRobots {
                count: s.robots.len(),
                max: max as usize,
                holder: "this co-simulation holds (spawn --max-robots, up to 10,000)",
            }
        } else if let Some(r) = s.robots.iter().find(|r| !capacity.holds(r.id)) {
            ScenarioError::Syntax(format!(
                "robot {}: id is above the bus limit: this co-simulation holds robot ids 0 to {} (spawn --max-robots {max}; up to {})",
                r.id,
                max - 1,
                bus_types::MAX_ROBOTS
            ))
        } else {
            return Ok(());
        };
        Err(BadInput(ScenarioFileError {
            origin: self.robots_origin(),
            problem,
        }))
    }

    /// Loads the scenario and applies the overrides; errors are [`BadInput`].
    pub fn resolve(&self) -> Result<Scenario, BadInput> {
        let mut s = Scenario::load(&self.scenario)?;
        let origin = format!("{} (with command-line overrides)", self.scenario);
        let bad = |problem| ScenarioFileError {
            origin: origin.clone(),
            problem,
        };
        match (self.formation, self.robots) {
            (_, Some(0)) => {
                return Err(bad(ScenarioError::Syntax(
                    "--robots 0: a formation needs at least 1 robot (a leader); give --robots 1 or more".into(),
                ))
                .into());
            }
            (_, Some(n)) if n > scenario::MAX_ROBOT_ID + 1 => {
                return Err(bad(ScenarioError::Syntax(format!(
                    "--robots {n}: a scenario holds at most {} robots (ids 0 to {})",
                    scenario::MAX_ROBOT_ID + 1,
                    scenario::MAX_ROBOT_ID
                )))
                .into());
            }
            (Some(shape), Some(n)) => {
                let spacing = self.spacing.unwrap_or(DEFAULT_SPACING);
                if !(spacing > 0.0 && spacing.is_finite()) {
                    return Err(bad(ScenarioError::Syntax(format!(
                        "--spacing {spacing}: --formation needs a spacing > 0, in m"
                    )))
                    .into());
                }
                let law = self.law.unwrap_or_default();
                s = generate_with_law(&s, shape, n, spacing, law).resolved();
                // A spacing can put the far robots beyond the sanity bounds: say which flags.
                s.validate().map_err(|e| {
                    bad(ScenarioError::Syntax(format!(
                        "--robots {n} --formation {shape} --spacing {spacing}: {e}"
                    )))
                })?;
            }
            (None, Some(n)) if n as usize != s.robots.len() => {
                return Err(bad(ScenarioError::Syntax(format!(
                    "--robots {n}: scenario {} has {} (add --formation wedge|column|tree to generate {})",
                    self.scenario,
                    count(s.robots.len(), "robot"),
                    count(n as usize, "robot")
                )))
                .into());
            }
            _ => {}
        }
        if let Some(d) = self.duration {
            s.duration = d;
        }
        if self.no_nn {
            s.control.neural_network = false;
        }
        if self.no_load_change {
            s.plant.load_change = None;
        }
        if let Some(d) = self.link_delay {
            s.link.delay_ticks = d;
        }
        if let Some(p) = self.link_drop {
            s.link.drop_probability = p;
        }
        if let Some(seed) = self.seed {
            s.link.seed = seed;
        }
        s.validate().map_err(bad)?;
        Ok(s)
    }
}

/// The files of a run's output directory.
#[derive(Clone, Debug)]
pub struct OutDir {
    /// The directory.
    pub dir: PathBuf,
}

impl OutDir {
    /// Creates `dir` (and parents) if needed.
    pub fn create(dir: &Path) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
        })
    }

    /// `DIR/trajectory.csv`.
    pub fn trajectory(&self) -> PathBuf {
        self.dir.join("trajectory.csv")
    }

    /// `DIR/summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// `DIR/adaptation.csv`.
    pub fn adaptation(&self) -> PathBuf {
        self.dir.join("adaptation.csv")
    }

    /// `DIR/link.csv`.
    pub fn link(&self) -> PathBuf {
        self.dir.join("link.csv")
    }

    /// `DIR/warnings.csv`.
    pub fn warnings(&self) -> PathBuf {
        self.dir.join("warnings.csv")
    }

    /// `DIR/membership.csv`.
    pub fn membership(&self) -> PathBuf {
        self.dir.join("membership.csv")
    }

    /// Opens `trajectory.csv`, `adaptation.csv`, `membership.csv`, with `link` `link.csv` and
    /// with `warnings` `warnings.csv`, for writing; every error of the logs names its file.
    /// `membership.csv` is written by every run, header only when no robot joins or leaves
    /// (always so in `simulate`), so that a run directory has the same files whichever command
    /// wrote it.
    pub fn run_log(
        &self,
        link: bool,
        warnings: bool,
    ) -> std::io::Result<lockstep::log::RunLog<lockstep::log::LogFile>> {
        lockstep::log::RunLog::create(
            &self.trajectory(),
            &self.adaptation(),
            link.then(|| self.link()).as_deref(),
            warnings.then(|| self.warnings()).as_deref(),
        )?
        .with_membership(lockstep::log::LogFile::create(&self.membership())?)
    }

    /// The paths of the run's logs (by their CSV names; with `link` `link.csv` and with
    /// `warnings` `warnings.csv`).
    pub fn log_paths(&self, link: bool, warnings: bool) -> lockstep::log::LogPaths {
        lockstep::log::LogPaths {
            trajectory: self.trajectory(),
            adaptation: self.adaptation(),
            link: link.then(|| self.link()),
            warnings: warnings.then(|| self.warnings()),
            membership: self.membership(),
        }
    }

    /// Opens the run's logs as [`run_log`](Self::run_log) does, in the format and keeping the
    /// ticks `options` say (the other format's logs in `DIR` are removed).
    pub fn logs(
        &self,
        link: bool,
        warnings: bool,
        options: lockstep::log::LogOptions,
    ) -> std::io::Result<lockstep::log::Logs> {
        lockstep::log::Logs::create(&self.log_paths(link, warnings), options)
    }

    /// `DIR/plant.toml`: the plant process's configuration.
    pub fn plant_config(&self) -> PathBuf {
        self.dir.join("plant.toml")
    }

    /// `DIR/scenario.toml`.
    pub fn scenario(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }

    /// Writes the resolved scenario to `DIR/scenario.toml`.
    pub fn write_scenario(&self, s: &Scenario) -> anyhow::Result<()> {
        let text = format!(
            "# The fully resolved scenario of this run, every default filled in.\n\
             # `orchestrator simulate --scenario THIS_FILE` reproduces the run byte for byte.\n{}",
            s.to_toml()
        );
        write_whole(&self.scenario(), text.as_bytes())
    }

    /// Writes `summary.json`.
    pub fn write_summary(&self, summary: &crate::summary::Summary) -> anyhow::Result<()> {
        let json = serde_json::to_string_pretty(summary)?;
        write_whole(&self.summary(), (json + "\n").as_bytes())
    }
}

/// Writes `bytes` to `path`; a write that fails (a full disk) removes what it wrote, so that no
/// output is left cut short.
fn write_whole(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(path, bytes).map_err(|e| {
        let _ = std::fs::remove_file(path);
        anyhow::anyhow!("cannot write {}: {e}", path.display())
    })
}
