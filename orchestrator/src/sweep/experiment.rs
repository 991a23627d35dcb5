//! An experiment file: a base scenario (or a generated formation), the fields fixed for every
//! run, the axes and how they are sampled, the runner and the metrics kept; and the plan it
//! gives: one resolved scenario per run, each checked before anything runs.
//!
//! ```toml
//! name = "delay-and-gains"
//! [base]                               # optional: default the paper's wedge-s-curve
//! scenario = "wedge-s-curve"          # a built-in name, or a file (relative to this one)
//! formation = { shape = "wedge", robots = 5, law = "paper", spacing = 2.0 }   # optional
//! [set]                                # the same in every run
//! duration = 10.0
//! [axes]                               # in this order: the first varies slowest
//! "link.delay_ticks" = [0, 5, 10, 20]
//! "robots[1].controller.k1" = [4.0, 6.0, 8.0]
//! "plant.load_change.mass" = { range = [0.0, 5.0], steps = 6 }
//! "link.seed" = { seeds = 50 }
//! [sample]                             # optional; default: the full grid
//! random = 100                         # 100 points of the other axes, drawn with `seed`
//! seed = 1
//! [run]
//! runner = "simulate"                  # default; "spawn" for scenarios with their own agents
//! [metrics]
//! keep = ["separation.rms", "bearing.rms", "max_abs_u"]
//! aggregate = ["mean", "max"]          # over the followers (leaders for their own errors)
//! per_robot = false
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use scenario::formation::{generate_with_law, FormationLaw, Shape};
use scenario::Scenario;
use serde::{Deserialize, Serialize};

use super::path::FieldPath;
use crate::setup::BadInput;

/// The built-in scenarios' names (a base that is not a file).
static BUILTIN_NAMES: std::sync::LazyLock<Vec<&'static str>> =
    std::sync::LazyLock::new(|| scenario::BUILTIN.iter().map(|(n, _)| *n).collect());

/// Largest number of runs one experiment may plan.
pub const MAX_RUNS: usize = 1_000_000;

/// One axis: a field and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The field's path, as written.
    pub path: String,
    /// Where it goes.
    pub target: Target,
    /// The values, in order (for a random sample: the choices; empty for a drawn range).
    pub values: Vec<toml::Value>,
    /// For a random sample of a `range` without `steps`: its bounds.
    pub range: Option<(f64, f64)>,
    /// A `{ seeds = N }` axis: Monte Carlo replications, always crossed with the others.
    pub seeds: bool,
}

/// Where an axis's value goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A field of the scenario.
    Field(FieldPath),
    /// A parameter of the generated formation.
    Formation(FormationKey),
}

/// The parameters of a generated formation an axis may vary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FormationKey {
    /// `formation.robots`.
    Robots,
    /// `formation.shape`.
    Shape,
    /// `formation.law`.
    Law,
    /// `formation.spacing`.
    Spacing,
}

/// The generated formation of `[base] formation`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    /// `wedge`, `column` or `tree`.
    #[serde(default = "default_shape")]
    pub shape: String,
    /// Number of robots.
    pub robots: u32,
    /// `paper` or `trail`.
    #[serde(default = "default_law")]
    pub law: String,
    /// Spacing, in m.
    #[serde(default = "default_spacing")]
    pub spacing: f64,
}

fn default_shape() -> String {
    "wedge".into()
}
fn default_law() -> String {
    "paper".into()
}
fn default_spacing() -> f64 {
    crate::setup::DEFAULT_SPACING
}

/// What runs each scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Runner {
    /// `spawn` when a robot has its own agent program, else `simulate`.
    #[default]
    Auto,
    /// `orchestrator simulate`, one process.
    Simulate,
    /// `orchestrator spawn`, the multi-process co-simulation.
    Spawn,
}

impl fmt::Display for Runner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Runner::Auto => "auto",
            Runner::Simulate => "simulate",
            Runner::Spawn => "spawn",
        })
    }
}

/// `[run]`: how each run is made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunOptions {
    /// The runner.
    pub runner: Runner,
    /// `csv` or `parquet` (the runs' own logs; the results table is written in both).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_format: Option<String>,
    /// Log every N-th tick (`summary.json` is computed from every tick anyway).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_every: Option<u64>,
}

impl RunOptions {
    /// The flags these options add to the runner's command line.
    pub fn flags(&self) -> Vec<String> {
        let mut f = Vec::new();
        if let Some(x) = &self.log_format {
            f.extend(["--log-format".into(), x.clone()]);
        }
        if let Some(n) = self.log_every {
            f.extend(["--log-every".into(), n.to_string()]);
        }
        f
    }
}

/// An aggregate over the robots of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregate {
    /// Arithmetic mean, summed in id order.
    Mean,
    /// Median (the mean of the middle two for an even count).
    Median,
    /// Largest: the worst robot.
    Max,
    /// Smallest.
    Min,
}

impl Aggregate {
    /// Its name in a column.
    pub fn name(self) -> &'static str {
        match self {
            Aggregate::Mean => "mean",
            Aggregate::Median => "median",
            Aggregate::Max => "max",
            Aggregate::Min => "min",
        }
    }

    /// Of `values` (in id order); `None` when there are none.
    pub fn of(self, values: &[f64]) -> Option<f64> {
        if values.is_empty() {
            return None;
        }
        Some(match self {
            Aggregate::Mean => values.iter().sum::<f64>() / values.len() as f64,
            Aggregate::Median => median(values),
            Aggregate::Max => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Min => values.iter().copied().fold(f64::INFINITY, f64::min),
        })
    }
}

/// The median of `values` (not empty): the middle one, or the mean of the middle two.
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// `[metrics]`: which `summary.json` fields become columns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSpec {
    /// `separation.rms`, `bearing.max_abs_after_2s`, `heading.rms`, `max_abs_u`, ...
    pub keep: Vec<String>,
    /// Aggregates over the robots that have the metric: the followers for `separation` and
    /// `bearing`, the leaders for `position` and `heading`, the followers for `max_abs_u`.
    pub aggregate: Vec<Aggregate>,
    /// Also one column per robot and metric (`robot1.separation.rms`).
    pub per_robot: bool,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        Self {
            keep: [
                "separation.rms",
                "separation.max_abs",
                "separation.rms_after_2s",
                "bearing.rms",
                "bearing.max_abs",
                "bearing.rms_after_2s",
                "max_abs_u",
            ]
            .map(String::from)
            .to_vec(),
            aggregate: vec![Aggregate::Mean, Aggregate::Max],
            per_robot: false,
        }
    }
}

/// The error signals of `summary.json` and the robots that have them.
pub const FOLLOWER_ERRORS: [&str; 2] = ["separation", "bearing"];
/// The leaders' error signals.
pub const LEADER_ERRORS: [&str; 2] = ["position", "heading"];
/// The statistics of each error signal.
pub const STATISTICS: [&str; 5] = [
    "rms",
    "max_abs",
    "rms_after_2s",
    "max_abs_after_2s",
    "final_value",
];

/// A metric: a statistic of an error signal, or `max_abs_u`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Metric {
    /// As written: `separation.rms`.
    pub name: String,
    /// The error signal (`None` for `max_abs_u`).
    pub signal: Option<String>,
    /// The statistic.
    pub statistic: String,
    /// Whether leaders (rather than followers) have it.
    pub leaders: bool,
}

impl Metric {
    /// Parses a metric's name, or says which there are.
    pub fn parse(name: &str) -> Result<Self, String> {
        if name == "max_abs_u" {
            return Ok(Self {
                name: name.into(),
                signal: None,
                statistic: name.into(),
                leaders: false,
            });
        }
        if let Some((signal, stat)) = name.split_once('.') {
            let follower = FOLLOWER_ERRORS.contains(&signal);
            if (follower || LEADER_ERRORS.contains(&signal)) && STATISTICS.contains(&stat) {
                return Ok(Self {
                    name: name.into(),
                    signal: Some(signal.into()),
                    statistic: stat.into(),
                    leaders: !follower,
                });
            }
        }
        Err(format!(
            "unknown metric `{name}`: a metric is `max_abs_u` or SIGNAL.STATISTIC with SIGNAL one of {} (followers), {} (leaders) and STATISTIC one of {}",
            FOLLOWER_ERRORS.join(", "),
            LEADER_ERRORS.join(", "),
            STATISTICS.join(", ")
        ))
    }

    /// Its value for one robot of a summary, if the robot has it.
    pub fn of(&self, robot: &crate::summary::RobotSummary) -> Option<f64> {
        let is_follower = robot.role == "follower";
        if is_follower == self.leaders {
            return None;
        }
        let Some(signal) = &self.signal else {
            return Some(robot.max_abs_u);
        };
        let s = robot.errors.get(signal)?;
        match self.statistic.as_str() {
            "rms" => s.rms,
            "max_abs" => s.max_abs,
            "rms_after_2s" => s.rms_after_2s,
            "max_abs_after_2s" => s.max_abs_after_2s,
            _ => s.final_value,
        }
    }
}

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    name: Option<String>,
    #[serde(default)]
    base: RawBase,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    axes: toml::Table,
    #[serde(default)]
    sample: RawSample,
    #[serde(default)]
    run: RunOptions,
    #[serde(default)]
    metrics: MetricsSpec,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBase {
    #[serde(default = "default_scenario")]
    scenario: String,
    formation: Option<FormationSpec>,
}

fn default_scenario() -> String {
    "wedge-s-curve".into()
}

impl Default for RawBase {
    fn default() -> Self {
        Self {
            scenario: default_scenario(),
            formation: None,
        }
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    random: Option<usize>,
    #[serde(default)]
    seed: u64,
}

/// How the axes are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sample {
    /// Every combination.
    Grid,
    /// `points` draws of the non-seed axes (each value uniform among its choices, a range
    /// uniform between its bounds), each crossed with every seed.
    Random {
        /// Points drawn.
        points: usize,
        /// Seed of the draw (SplitMix64).
        seed: u64,
    },
}

/// An experiment, read and checked.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// Its name (default: the file's stem).
    pub name: String,
    /// The file it was read from.
    pub file: PathBuf,
    /// The base scenario, resolved.
    pub base: Scenario,
    /// The base scenario's file as written: the fields it leaves out take their defaults only
    /// after the axes are set (a `friction_seed` axis draws the frictions the file omits).
    base_table: toml::Table,
    /// Its name or path, as `[base] scenario` gives it.
    pub base_name: String,
    /// The generated formation, if any.
    pub formation: Option<FormationSpec>,
    /// Fields fixed for every run, in file order.
    pub set: Vec<(FieldPath, toml::Value)>,
    /// The axes, in file order.
    pub axes: Vec<Axis>,
    /// How they are sampled.
    pub sample: Sample,
    /// How each run is made.
    pub run: RunOptions,
    /// The metrics kept.
    pub metrics: Vec<Metric>,
    /// The aggregates of each metric.
    pub aggregates: Vec<Aggregate>,
    /// Whether each robot's metrics are kept too.
    pub per_robot: bool,
}

/// One run of the plan.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Its number, from 0, in plan order.
    pub index: usize,
    /// The value of each axis, in axis order.
    pub values: Vec<toml::Value>,
    /// The resolved scenario, as the run's `scenario.toml` holds it.
    pub scenario_toml: String,
    /// Whether a robot has its own agent program.
    pub has_own_agents: bool,
}

fn bad(file: &Path, message: String) -> BadInput {
    BadInput::in_file(file, message)
}

impl Experiment {
    /// Reads and checks an experiment file (not the runs: see [`Experiment::plan`]).
    pub fn load(file: &Path) -> Result<Self, BadInput> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| bad(file, format!("cannot read the experiment file: {e}")))?;
        let raw: RawExperiment =
            toml::from_str(&text).map_err(|e| bad(file, e.message().trim().to_string()))?;
        let order = key_order(&text);
        let folder = file.parent().unwrap_or(Path::new("."));
        let base_name = match Path::new(&raw.base.scenario) {
            p if p.is_relative() && folder.join(p).is_file() => {
                folder.join(p).display().to_string()
            }
            _ => raw.base.scenario.clone(),
        };
        let base = Scenario::load(&base_name).map_err(BadInput::from)?;
        let base_table: toml::Table = Scenario::text_of(&base_name)
            .map_err(BadInput::from)?
            .parse()
            .map_err(|e: toml::de::Error| bad(file, format!("{base_name}: {}", e.message())))?;
        let mut set = Vec::new();
        for (path, value) in flatten(&raw.set, "", &order.set, false) {
            let p = FieldPath::parse(&path).map_err(|e| bad(file, format!("[set] {e}")))?;
            set.push((p, value));
        }
        let mut axes = Vec::new();
        for (path, spec) in flatten(&raw.axes, "", &order.axes, true) {
            axes.push(
                axis(&path, spec, raw.sample.random.is_some())
                    .map_err(|e| bad(file, format!("axis `{path}`: {e}")))?,
            );
        }
        if let Some(a) = axes
            .iter()
            .find(|a| matches!(a.target, Target::Formation(_)) && raw.base.formation.is_none())
        {
            return Err(bad(
                file,
                format!(
                    "axis `{}`: it varies the generated formation, but [base] names none (add `formation = {{ shape = \"wedge\", robots = 3 }}`)",
                    a.path
                ),
            ));
        }
        let sample = match raw.sample.random {
            None => Sample::Grid,
            Some(0) => {
                return Err(bad(
                    file,
                    "[sample] random = 0: draw at least 1 point".into(),
                ))
            }
            Some(points) => Sample::Random {
                points,
                seed: raw.sample.seed,
            },
        };
        let metrics = raw
            .metrics
            .keep
            .iter()
            .map(|m| Metric::parse(m))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(file, format!("[metrics] {e}")))?;
        if let Some(n) = raw.run.log_every.filter(|&n| n == 0) {
            return Err(bad(
                file,
                format!("[run] log_every = {n}: log every 1 or more ticks"),
            ));
        }
        if let Some(f) = raw
            .run
            .log_format
            .as_deref()
            .filter(|f| !["csv", "parquet"].contains(f))
        {
            return Err(bad(
                file,
                format!("[run] log_format = \"{f}\": csv or parquet"),
            ));
        }
        let name = raw.name.unwrap_or_else(|| {
            file.file_stem()
                .map_or("sweep".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(Self {
            name,
            file: file.to_path_buf(),
            base,
            base_table,
            base_name,
            formation: raw.base.formation,
            set,
            axes,
            sample,
            run: raw.run,
            metrics,
            aggregates: raw.metrics.aggregate,
            per_robot: raw.metrics.per_robot,
        })
    }

    /// The values of every run, in plan order: the grid with the first axis slowest, or the
    /// random points, each crossed with the seeds (seed axes vary fastest).
    pub fn points(&self) -> Result<Vec<Vec<toml::Value>>, BadInput> {
        let sizes: Vec<usize> = self.axes.iter().map(|a| a.values.len().max(1)).collect();
        let total = |sizes: &[usize]| {
            sizes
                .iter()
                .try_fold(1usize, |n, &s| n.checked_mul(s).filter(|&n| n <= MAX_RUNS))
        };
        let too_many = || {
            bad(
                &self.file,
                format!("the experiment plans more than {MAX_RUNS} runs"),
            )
        };
        match self.sample {
            Sample::Grid => {
                let n = total(&sizes).ok_or_else(too_many)?;
                Ok((0..n)
                    .map(|mut i| {
                        let mut values = vec![toml::Value::Boolean(false); self.axes.len()];
                        for (a, axis) in self.axes.iter().enumerate().rev() {
                            values[a] = axis.values[i % sizes[a]].clone();
                            i /= sizes[a];
                        }
                        values
                    })
                    .collect())
            }
            Sample::Random { points, seed } => {
                let seeds: Vec<usize> = self
                    .axes
                    .iter()
                    .enumerate()
                    .filter(|(_, a)| a.seeds)
                    .map(|(i, _)| i)
                    .collect();
                let seed_sizes: Vec<usize> = seeds.iter().map(|&i| sizes[i]).collect();
                let per_point = total(&seed_sizes).ok_or_else(too_many)?;
                points
                    .checked_mul(per_point)
                    .filter(|&n| n <= MAX_RUNS)
                    .ok_or_else(too_many)?;
                let mut rng = SplitMix64(seed);
                let mut out = Vec::with_capacity(points * per_point);
                for _ in 0..points {
                    let drawn: Vec<toml::Value> = self
                        .axes
                        .iter()
                        .map(|a| match (a.seeds, a.range) {
                            (true, _) => toml::Value::Boolean(false),
                            (false, Some((lo, hi))) => (lo + (hi - lo) * rng.unit()).into(),
                            (false, None) => {
                                a.values[(rng.next() % a.values.len() as u64) as usize].clone()
                            }
                        })
                        .collect();
                    for mut j in 0..per_point {
                        let mut values = drawn.clone();
                        for (s, &a) in seeds.iter().enumerate().rev() {
                            values[a] = self.axes[a].values[j % seed_sizes[s]].clone();
                            j /= seed_sizes[s];
                        }
                        out.push(values);
                    }
                }
                Ok(out)
            }
        }
    }

    /// Every run's scenario, resolved and checked; the first problem names the axis (each value
    /// is first tried alone on the base) or the run and all its values.
    pub fn plan(&self) -> Result<Vec<PlannedRun>, BadInput> {
        // Each axis value alone on the base first, so that a rejected value names its axis.
        for (a, axis) in self.axes.iter().enumerate() {
            for v in &axis.values {
                let mut values: Vec<Option<&toml::Value>> = vec![None; self.axes.len()];
                values[a] = Some(v);
                self.scenario(&values).map_err(|e| {
                    bad(
                        &self.file,
                        format!("axis `{}` = {}: {e}", axis.path, show(v)),
                    )
                })?;
            }
        }
        let points = self.points()?;
        let mut runs = Vec::with_capacity(points.len());
        for (index, values) in points.into_iter().enumerate() {
            let refs: Vec<Option<&toml::Value>> = values.iter().map(Some).collect();
            let s = self.scenario(&refs).map_err(|e| {
                let named: Vec<String> = self
                    .axes
                    .iter()
                    .zip(&values)
                    .map(|(a, v)| format!("{} = {}", a.path, show(v)))
                    .collect();
                bad(
                    &self.file,
                    format!("run {index} ({}): {e}", named.join(", ")),
                )
            })?;
            runs.push(PlannedRun {
                index,
                values,
                has_own_agents: s.robots.iter().any(|r| r.agent.is_some()),
                scenario_toml: s.to_toml(),
            });
        }
        Ok(runs)
    }

    /// The runner of a run.
    pub fn runner_of(&self, run: &PlannedRun) -> Runner {
        match self.run.runner {
            Runner::Auto if run.has_own_agents => Runner::Spawn,
            Runner::Auto => Runner::Simulate,
            r => r,
        }
    }

    /// The scenario of one combination of axis values (`None`: the axis keeps the base's).
    fn scenario(&self, values: &[Option<&toml::Value>]) -> Result<Scenario, String> {
        let mut table = self.base_table.clone();
        if let Some(f) = &self.formation {
            let mut f = f.clone();
            for (axis, v) in self.axes.iter().zip(values) {
                if let (Target::Formation(key), Some(v)) = (&axis.target, v) {
                    set_formation(&mut f, *key, v)?;
                }
            }
            let shape: Shape = f.shape.parse()?;
            let law: FormationLaw = f.law.parse()?;
            if f.robots == 0 || f.robots > scenario::MAX_ROBOT_ID + 1 {
                return Err(format!(
                    "formation.robots = {}: from 1 to {}",
                    f.robots,
                    scenario::MAX_ROBOT_ID + 1
                ));
            }
            if !(f.spacing > 0.0 && f.spacing.is_finite()) {
                return Err(format!("formation.spacing = {}: > 0, in m", f.spacing));
            }
            // From the base as written (unresolved: frictions it omits stay to be drawn).
            let written: Scenario = toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| e.message().to_string())?;
            let s = generate_with_law(&written, shape, f.robots, f.spacing, law);
            let toml::Value::Table(t) =
                toml::Value::try_from(&s).map_err(|e| format!("cannot write the scenario: {e}"))?
            else {
                unreachable!("a scenario is a table")
            };
            table = t;
        }
        for (path, v) in &self.set {
            path.set(&mut table, v.clone())
                .map_err(|e| format!("[set] `{path}`: {e}"))?;
        }
        for (axis, v) in self.axes.iter().zip(values) {
            if let (Target::Field(path), Some(v)) = (&axis.target, v) {
                path.set(&mut table, (*v).clone())?;
            }
        }
        let text =
            toml::to_string(&table).map_err(|e| format!("cannot write the scenario: {e}"))?;
        // The line and column of the problem are in this generated text, not the user's file.
        let mut s = Scenario::from_toml(&text, "the scenario").map_err(|e| {
            let m = e.problem.to_string();
            match m.rfind(" (at line ") {
                Some(i) if m.ends_with(')') => m[..i].to_string(),
                _ => m,
            }
        })?;
        if !BUILTIN_NAMES.contains(&self.base_name.as_str()) {
            s.anchor_agents_at(Path::new(&self.base_name));
        }
        Ok(s)
    }
}

/// Sets one parameter of a generated formation.
fn set_formation(f: &mut FormationSpec, key: FormationKey, v: &toml::Value) -> Result<(), String> {
    let want = |what: &str| format!("formation.{key:?}: {} is not {what}", show(v)).to_lowercase();
    match key {
        FormationKey::Robots => {
            f.robots = v
                .as_integer()
                .and_then(|n| u32::try_from(n).ok())
                .ok_or_else(|| want("a number of robots"))?
        }
        FormationKey::Spacing => {
            f.spacing = v
                .as_float()
                .or(v.as_integer().map(|n| n as f64))
                .ok_or_else(|| want("a spacing in m"))?
        }
        FormationKey::Shape => f.shape = v.as_str().ok_or_else(|| want("a shape"))?.into(),
        FormationKey::Law => f.law = v.as_str().ok_or_else(|| want("a law"))?.into(),
    }
    Ok(())
}

/// A value as TOML writes it.
pub fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("\"{s}\""),
        other => other.to_string(),
    }
}

/// One axis from its spec: a list of values, `{ values = [...] }`, `{ range = [lo, hi], steps
/// = N }` or `{ seeds = N }` (the values 0 to N - 1).
fn axis(path: &str, spec: toml::Value, random: bool) -> Result<Axis, String> {
    let target = match path.split_once('.') {
        Some(("formation", key)) => Target::Formation(match key {
            "robots" => FormationKey::Robots,
            "shape" => FormationKey::Shape,
            "law" => FormationKey::Law,
            "spacing" => FormationKey::Spacing,
            _ => {
                return Err(format!(
                    "a generated formation has robots, shape, law and spacing, not `{key}`"
                ))
            }
        }),
        _ => Target::Field(FieldPath::parse(path)?),
    };
    let mut axis = Axis {
        path: path.to_string(),
        target,
        values: Vec::new(),
        range: None,
        seeds: false,
    };
    match spec {
        toml::Value::Array(values) => axis.values = values,
        toml::Value::Table(mut t) => {
            if let Some(v) = t.remove("values") {
                let toml::Value::Array(values) = v else {
                    return Err("`values` must be an array".into());
                };
                axis.values = values;
            } else if let Some(n) = t.remove("seeds") {
                let n = n
                    .as_integer()
                    .filter(|&n| n >= 1 && n as usize <= MAX_RUNS)
                    .ok_or("`seeds` must be a number of seeds from 1")?;
                let first = match t.remove("first") {
                    Some(f) => f
                        .as_integer()
                        .filter(|&f| f >= 0)
                        .ok_or("`first` must be a seed >= 0")?,
                    None => 0,
                };
                axis.values = (first..first + n).map(toml::Value::Integer).collect();
                axis.seeds = true;
            } else if let Some(r) = t.remove("range") {
                let bounds = r
                    .as_array()
                    .map(|a| a.iter().filter_map(number).collect::<Vec<f64>>())
                    .filter(|b| b.len() == 2 && b.iter().all(|x| x.is_finite()))
                    .ok_or("`range` must be [low, high], two finite numbers")?;
                let (lo, hi) = (bounds[0], bounds[1]);
                match t.remove("steps") {
                    Some(n) => {
                        let n = n
                            .as_integer()
                            .filter(|&n| n >= 1 && n as usize <= MAX_RUNS)
                            .ok_or("`steps` must be a number of values from 1")?
                            as usize;
                        axis.values = (0..n)
                            .map(|i| {
                                let x = if n == 1 {
                                    lo
                                } else if i == n - 1 {
                                    hi
                                } else {
                                    lo + (hi - lo) * i as f64 / (n - 1) as f64
                                };
                                toml::Value::Float(x)
                            })
                            .collect();
                    }
                    None if random => axis.range = Some((lo, hi)),
                    None => {
                        return Err(
                            "a range needs `steps` in a grid (or draw it: [sample] random = N)"
                                .into(),
                        )
                    }
                }
            } else {
                return Err(
                    "an axis is a list of values, { values = [...] }, { range = [low, high], steps = N } or { seeds = N }"
                        .into(),
                );
            }
            if let Some(k) = t.keys().next() {
                return Err(format!("unknown key `{k}` in the axis"));
            }
        }
        other => {
            return Err(format!(
            "an axis is a list of values or a table, not {} (a value for every run goes in [set])",
            other.type_str()
        ))
        }
    }
    if axis.values.is_empty() && axis.range.is_none() {
        return Err("the axis has no values".into());
    }
    if axis.seeds && random && axis.range.is_some() {
        return Err("a seed axis cannot be a range".into());
    }
    Ok(axis)
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or(v.as_integer().map(|i| i as f64))
}

/// The order of the leaves under `[set]` and `[axes]` as written (TOML tables are read sorted).
#[derive(Default)]
struct KeyOrder {
    set: Vec<String>,
    axes: Vec<String>,
}

fn key_order(text: &str) -> KeyOrder {
    let Ok(doc) = text.parse::<toml_edit::DocumentMut>() else {
        return KeyOrder::default();
    };
    let walk = |name: &str, axes: bool| {
        let mut out = Vec::new();
        if let Some(t) = doc.get(name).and_then(|i| i.as_table_like()) {
            walk_edit(t, "", axes, &mut out);
        }
        out
    };
    KeyOrder {
        set: walk("set", false),
        axes: walk("axes", true),
    }
}

fn is_axis_spec_keys<'a>(mut keys: impl Iterator<Item = &'a str>) -> bool {
    keys.any(|k| ["values", "seeds", "range"].contains(&k))
}

fn walk_edit(t: &dyn toml_edit::TableLike, prefix: &str, axes: bool, out: &mut Vec<String>) {
    for (k, item) in t.iter() {
        let path = join(prefix, k);
        match item.as_table_like() {
            Some(sub) if !(axes && is_axis_spec_keys(sub.iter().map(|(k, _)| k))) => {
                walk_edit(sub, &path, axes, out)
            }
            _ => out.push(path),
        }
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The leaves of `table` as (path, value), in `order` (then any others, sorted).
fn flatten(
    table: &toml::Table,
    prefix: &str,
    order: &[String],
    axes: bool,
) -> Vec<(String, toml::Value)> {
    fn leaves(t: &toml::Table, prefix: &str, axes: bool, out: &mut Vec<(String, toml::Value)>) {
        for (k, v) in t {
            let path = join(prefix, k);
            match v {
                toml::Value::Table(sub)
                    if !(axes && is_axis_spec_keys(sub.keys().map(String::as_str))) =>
                {
                    leaves(sub, &path, axes, out)
                }
                _ => out.push((path, v.clone())),
            }
        }
    }
    let mut out = Vec::new();
    leaves(table, prefix, axes, &mut out);
    out.sort_by_key(|(p, _)| order.iter().position(|o| o == p).unwrap_or(usize::MAX));
    out
}

/// SplitMix64 (Steele, Lea, Flood 2014), written out so that a drawn sample never changes under
/// a dependency upgrade (as the scenario's friction draw).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn experiment(text: &str) -> Result<Experiment, String> {
        let dir = std::env::temp_dir().join(format!("sweep-exp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(format!("e{}.toml", text.len()));
        std::fs::write(&file, text).unwrap();
        let e = Experiment::load(&file).map_err(|e| e.to_string());
        let _ = std::fs::remove_file(&file);
        e
    }

    #[test]
    fn a_grid_varies_the_first_axis_slowest_and_keeps_the_file_order() {
        let e = experiment(
            "[base]\nscenario = \"wedge-s-curve\"\n[set]\nduration = 0.1\n[axes]\n\
             \"link.delay_ticks\" = [0, 5]\nfollower_gains.k1 = [4.0, 6.0, 8.0]\n\
             \"link.seed\" = { seeds = 2 }\n",
        )
        .unwrap();
        let paths: Vec<&str> = e.axes.iter().map(|a| a.path.as_str()).collect();
        assert_eq!(
            paths,
            ["link.delay_ticks", "follower_gains.k1", "link.seed"]
        );
        let runs = e.plan().unwrap();
        assert_eq!(runs.len(), 12);
        let v = |r: usize| -> Vec<String> { runs[r].values.iter().map(show).collect() };
        assert_eq!(v(0), ["0", "4.0", "0"]);
        assert_eq!(v(1), ["0", "4.0", "1"]);
        assert_eq!(v(2), ["0", "6.0", "0"]);
        assert_eq!(v(11), ["5", "8.0", "1"]);
        let s = Scenario::from_toml(&runs[11].scenario_toml, "run 11").unwrap();
        assert_eq!(
            (
                s.link.delay_ticks,
                s.follower_gains.k1,
                s.link.seed,
                s.duration
            ),
            (5, 8.0, 1, 0.1)
        );
    }

    #[test]
    fn ranges_seeds_random_samples_and_formations() {
        let e = experiment(
            "[base]\nformation = { shape = \"column\", robots = 3 }\n[set]\nduration = 0.1\n\
             [axes]\n\"plant.load_change.mass\" = { range = [0.0, 5.0] }\nformation.robots = [2, 4]\n\
             \"link.seed\" = { seeds = 3, first = 10 }\n[sample]\nrandom = 4\nseed = 9\n",
        )
        .unwrap();
        let runs = e.plan().unwrap();
        assert_eq!(runs.len(), 12, "4 points, each with 3 seeds");
        for point in runs.chunks(3) {
            let seeds: Vec<String> = point.iter().map(|r| show(&r.values[2])).collect();
            assert_eq!(seeds, ["10", "11", "12"]);
            assert!(point.iter().all(|r| r.values[..2] == point[0].values[..2]));
            let mass = point[0].values[0].as_float().unwrap();
            assert!((0.0..5.0).contains(&mass), "{mass}");
            let s = Scenario::from_toml(&point[0].scenario_toml, "run").unwrap();
            assert_eq!(
                s.robots.len() as i64,
                point[0].values[1].as_integer().unwrap()
            );
            assert_eq!(s.plant.load_change.unwrap().mass, mass);
        }
        let again = experiment(
            "[base]\nformation = { shape = \"column\", robots = 3 }\n[set]\nduration = 0.1\n\
             [axes]\n\"plant.load_change.mass\" = { range = [0.0, 5.0] }\nformation.robots = [2, 4]\n\
             \"link.seed\" = { seeds = 3, first = 10 }\n[sample]\nrandom = 4\nseed = 9\n",
        )
        .unwrap()
        .plan()
        .unwrap();
        assert!(
            runs.iter().zip(&again).all(|(a, b)| a.values == b.values),
            "a seeded draw repeats"
        );
        let grid = experiment("[base]\n[axes]\nx = { range = [1.0, 2.0], steps = 3 }\n");
        assert!(grid.is_ok() || grid.unwrap_err().contains("x"));
    }

    #[test]
    fn a_friction_seed_axis_draws_the_frictions_the_base_leaves_out() {
        let base = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/experiments/wedge-unknown-friction.toml"
        );
        for formation in ["", "formation = { shape = \"column\", robots = 3 }\n"] {
            let e = experiment(&format!(
                "[base]\nscenario = \"{base}\"\n{formation}[axes]\nfriction_seed = {{ seeds = 2 }}\n"
            ))
            .unwrap();
            let runs = e.plan().unwrap();
            let friction = |r: &PlannedRun| {
                let s = Scenario::from_toml(&r.scenario_toml, "run").unwrap();
                s.robots[1].friction.unwrap()
            };
            assert_ne!(friction(&runs[0]), friction(&runs[1]), "{formation}");
            assert_eq!(
                friction(&runs[1]),
                scenario::generated_friction(1, 1),
                "{formation}"
            );
        }
        // The paper's wedge writes its frictions: a seed changes none.
        let e = experiment("[base]\n[axes]\nfriction_seed = { seeds = 2 }\n").unwrap();
        let runs = e.plan().unwrap();
        let f =
            |r: &PlannedRun| Scenario::from_toml(&r.scenario_toml, "r").unwrap().robots[1].friction;
        assert_eq!(f(&runs[0]), f(&runs[1]));
    }

    #[test]
    fn unknown_paths_rejected_values_and_bad_specs_name_the_axis() {
        let err = |text: &str| {
            let e = match experiment(&format!("[base]\n[set]\nduration = 0.1\n{text}")) {
                Ok(e) => e.plan().map(|_| ()).unwrap_err().to_string(),
                Err(e) => e,
            };
            e
        };
        let e = err("[axes]\n\"link.dealy_ticks\" = [1, 2]\n");
        assert!(
            e.contains("axis `link.dealy_ticks`") && e.contains("dealy_ticks"),
            "{e}"
        );
        let e = err("[axes]\n\"link.drop_probability\" = [0.5, 1.5]\n");
        assert!(e.contains("axis `link.drop_probability` = 1.5"), "{e}");
        let e = err("[axes]\n\"robots[7].pose.x\" = [1.0]\n");
        assert!(e.contains("no robot of id 7"), "{e}");
        let e = err("[axes]\n\"robots[1].controller.k9\" = [1.0]\n");
        assert!(
            e.contains("axis `robots[1].controller.k9`") && e.contains("k9"),
            "{e}"
        );
        let e = err("[axes]\n\"plant.load_change.mass\" = { range = [0.0, 5.0] }\n");
        assert!(e.contains("needs `steps`"), "{e}");
        let e = err("[axes]\n\"link.seed\" = 3\n");
        assert!(e.contains("[set]"), "{e}");
        let e = err("[axes]\nformation.robots = [3]\n");
        assert!(e.contains("names none"), "{e}");
        let e = err("[metrics]\nkeep = [\"separation.mean\"]\n");
        assert!(e.contains("unknown metric `separation.mean`"), "{e}");
    }
}
