//! Scenarios: every number of a run, read from TOML, validated, and resolved (every default
//! filled in) so that the resolved file reproduces the run exactly.
//!
//! Units: lengths in m, times in s, speeds in m/s, turn rates in rad/s. Angles whose key ends in
//! `_deg` (bearings, initial headings, reference headings) are in **degrees** in the file; every
//! other angle is in radians. The defaults are the paper's (SPEC sections 1-6), written once, in
//! the `Default` impls of the parameter types.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

use plant::{Friction, PlantConfig, PlantParams, PlantRobotConfig, Pose, Slot};
use serde::{Deserialize, Serialize};

use crate::control::{AgentCommand, ControllerSpec};

use agents::follower::FollowerGains;
use agents::leader::LeaderGains;
use agents::rbf::RbfSettings;
use agents::reference::ReferenceSpec;

/// The built-in scenarios, selectable by name: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "wedge-s-curve",
        include_str!("../../../scenarios/wedge-s-curve.toml"),
    ),
    (
        "wedge-right-angle",
        include_str!("../../../scenarios/wedge-right-angle.toml"),
    ),
];

/// Most Gaussian units an RBF network may have (the paper's has 7).
pub const MAX_RBF_UNITS: usize = 10_000;

/// Most steps a bounded run may take: `2^53`, beyond which `t_k = k h` (an `f64`) can no longer
/// tell two ticks apart.
pub const MAX_TICKS: u64 = 1 << 53;

/// Largest robot id a scenario may use (ids index the plant's tables).
pub const MAX_ROBOT_ID: u32 = 4095;

/// One simulation run, as a scenario file describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, for humans and the logs.
    pub name: String,
    /// Duration `T`, in s; `inf` runs until stopped.
    pub duration: f64,
    /// Step `h`, in s. Default 0.001 (SPEC section 1 **[choice]**).
    #[serde(default = "default_step")]
    pub step: f64,
    /// Seed of the friction generator for robots without a `friction` table.
    #[serde(default)]
    pub friction_seed: u64,
    /// Switches of the controllers.
    #[serde(default)]
    pub control: ControlSettings,
    /// Body, load change and disturbance.
    #[serde(default)]
    pub plant: PlantParams,
    /// Gains of the leader law.
    #[serde(default)]
    pub leader_gains: LeaderGains,
    /// Gains of the follower law.
    #[serde(default)]
    pub follower_gains: FollowerGains,
    /// Shape of the RBF network.
    #[serde(default)]
    pub rbf: RbfSettings,
    /// The leader-follower link: delay and losses (default: the paper's perfect link).
    #[serde(default)]
    pub link: agents::link::LinkSettings,
    /// The virtual reference robot of the leaders.
    pub reference: ReferenceSpec,
    /// The robots, in any order.
    pub robots: Vec<RobotSpec>,
}

fn default_step() -> f64 {
    0.001
}

/// Switches of the controllers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSettings {
    /// Use the RBF estimate `f_hat` and robust term `rho_hat` in `u`. Default true; false is the
    /// "no NN" ablation of SPEC section 7.
    pub neural_network: bool,
    /// Clamp each motor voltage to `[-limit, limit]`, in V. Default none (the paper has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub voltage_limit: Option<f64>,
}

impl Default for ControlSettings {
    fn default() -> Self {
        Self {
            neural_network: true,
            voltage_limit: None,
        }
    }
}

/// An axle-midpoint pose in the file: heading in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// `x`, in m.
    pub x: f64,
    /// `y`, in m.
    pub y: f64,
    /// Heading, in **degrees**.
    pub theta_deg: f64,
}

impl PoseSpec {
    /// The pose with its heading in radians.
    pub fn to_pose(&self) -> Pose {
        Pose {
            x: self.x,
            y: self.y,
            theta: self.theta_deg.to_radians(),
        }
    }
}

/// One robot of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Robot id, unique, at most [`MAX_ROBOT_ID`].
    pub id: u32,
    /// Id of its leader; none for a robot that tracks the reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader: Option<u32>,
    /// Desired separation `l_d` to the leader, in m (followers only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub separation: Option<f64>,
    /// Desired bearing `psi_d` in the leader's frame, in **degrees** (followers only); +120 is
    /// behind the leader on its left.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bearing_deg: Option<f64>,
    /// Initial axle-midpoint pose; the robot starts at rest.
    pub pose: PoseSpec,
    /// Friction; drawn from the seeded generator when absent (see [`generated_friction`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<Friction>,
    /// Control law: a name, or a table `{ law = "NAME", ... }` with the law's parameters (see
    /// [`crate::laws`]). Default `paper`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
    /// The process that runs this robot's controller instead of the built-in `agent` (see
    /// [`AgentCommand`]); only `spawn` can run it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<AgentCommand>,
}

impl RobotSpec {
    /// The slot of a follower (its leader, separation and bearing), bearing in radians.
    pub fn slot(&self) -> Option<Slot> {
        Some(Slot {
            leader: self.leader?,
            separation: self.separation?,
            bearing: self.bearing_deg?.to_radians(),
        })
    }

    /// The robot's role, for humans.
    pub fn role(&self) -> &'static str {
        if self.leader.is_some() {
            "follower"
        } else {
            "leader"
        }
    }
}

/// A problem with a scenario's content.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid TOML, a missing or unknown field, or a value of the wrong type.
    #[error("{0}")]
    Syntax(String),
    /// No robot at all.
    #[error("robots: the scenario has no robot")]
    NoRobots,
    /// Two robots with one id.
    #[error("robots: robot id {id} appears more than once")]
    DuplicateId {
        /// The id.
        id: u32,
    },
    /// An id above [`MAX_ROBOT_ID`].
    #[error("robot {id}: id is above the largest allowed, {max}")]
    IdTooLarge {
        /// The id.
        id: u32,
        /// The limit.
        max: u32,
    },
    /// A leader id that is no robot.
    #[error("robot {robot}: leader {leader} is not a robot (robots: {known})")]
    UnknownLeader {
        /// The follower.
        robot: u32,
        /// Its leader id.
        leader: u32,
        /// The ids there are.
        known: IdList,
    },
    /// A robot whose leader is itself.
    #[error("robot {robot}: a robot cannot follow itself (leader = {robot})")]
    FollowsItself {
        /// The robot.
        robot: u32,
    },
    /// A cycle in the leader graph.
    #[error("robots: the leader graph has a cycle: {0}")]
    LeaderCycle(Cycle),
    /// Every robot has a leader.
    #[error("robots: every robot has a leader, so none tracks the reference (leave `leader` out of one)")]
    NoLeaderlessRobot,
    /// A follower without `separation` or `bearing_deg`.
    #[error("robot {robot}: a follower needs `{field}`")]
    MissingFollowerField {
        /// The follower.
        robot: u32,
        /// The missing key.
        field: &'static str,
    },
    /// `separation` or `bearing_deg` on a robot without a leader.
    #[error("robot {robot}: `{field}` is set but the robot has no `leader`")]
    FieldWithoutLeader {
        /// The robot.
        robot: u32,
        /// The key.
        field: &'static str,
    },
    /// A law that is not built in, or bad parameters of a law; or an empty agent command.
    #[error("robot {robot}: {problem}")]
    Controller {
        /// The robot.
        robot: u32,
        /// What is wrong, naming the law and the key.
        problem: String,
    },
    /// A number that is NaN or infinite.
    #[error("{field}: must be a finite number (got {})", shown(*.value))]
    NonFinite {
        /// Dotted key.
        field: String,
        /// The value.
        value: f64,
    },
    /// A number out of its range.
    #[error("{field}: must be {rule} (got {})", shown(*.value))]
    OutOfRange {
        /// Dotted key.
        field: String,
        /// The rule, e.g. "> 0".
        rule: &'static str,
        /// The value.
        value: f64,
    },
    /// Body constants whose actuator model is singular or not finite.
    #[error("plant.body: {constants} give a singular or non-finite actuator model (B, its inverse, a1, a2)")]
    DegenerateBody {
        /// The constants that enter the model, with their values.
        constants: String,
    },
    /// `h` does not divide `T`.
    #[error("step: {step} s does not divide duration {duration} s into whole ticks")]
    StepDoesNotDivide {
        /// `h`.
        step: f64,
        /// `T`.
        duration: f64,
    },
    /// A robot's pose or slot that the plant cannot simulate (see [`check_start`]).
    #[error("robot {robot}: {problem}")]
    BadStart {
        /// The robot.
        robot: u32,
        /// What is wrong, and with which key.
        problem: StartError,
    },
    /// A scenario text beyond [`crate::limits::MAX_SCENARIO_BYTES`], refused unread.
    #[error("the scenario is {bytes} bytes, more than the {max} bytes ({} MiB) a scenario may have", *.max >> 20)]
    TooLarge {
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// More robots than a scenario (or a co-simulation) holds.
    #[error("robots: {count} robots, more than the {max} (ids 0 to {}) {holder}", *.max - 1)]
    TooManyRobots {
        /// How many.
        count: usize,
        /// The limit.
        max: usize,
        /// Who holds at most `max`: `a scenario may hold`.
        holder: &'static str,
    },
    /// A string beyond its limit ([`crate::limits`]).
    #[error("{field}: {bytes} bytes long, more than the {max} bytes allowed")]
    TooLong {
        /// Dotted key.
        field: String,
        /// Its length.
        bytes: usize,
        /// The limit.
        max: usize,
    },
    /// A malformed piecewise schedule.
    #[error("reference.{field}: {problem}")]
    BadSchedule {
        /// The schedule's key.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
}

/// A list of robot ids, shown as `0, 1, 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct IdList(pub Vec<u32>);

impl fmt::Display for IdList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ids: Vec<String> = self.0.iter().map(u32::to_string).collect();
        f.write_str(&ids.join(", "))
    }
}

/// A leader cycle, shown as `1 -> 2 -> 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle(pub Vec<u32>);

impl fmt::Display for Cycle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ids: Vec<String> = self.0.iter().map(u32::to_string).collect();
        f.write_str(&ids.join(" -> "))
    }
}

/// A scenario problem, with the file (or built-in name) it is in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {problem}")]
pub struct ScenarioFileError {
    /// The file path or `built-in scenario NAME`.
    pub origin: String,
    /// The problem.
    pub problem: ScenarioError,
}

impl Scenario {
    /// Reads a scenario by built-in name or file path, validates it and resolves it.
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioFileError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml(text, &format!("built-in scenario {name}"));
        }
        let path = Path::new(name_or_path);
        let origin = path.display().to_string();
        let text = read_bounded(path, &origin).map_err(|e| match e {
            Read::Io(e) => {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                ScenarioFileError {
                    origin: name_or_path.to_string(),
                    problem: ScenarioError::Syntax(format!(
                        "cannot read the file ({e}); it is not a built-in scenario either (built-in: {})",
                        names.join(", ")
                    )),
                }
            }
            Read::Limit(e) => e,
        })?;
        Self::from_toml(&text, &origin)
    }

    /// Parses, validates and resolves a scenario; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioFileError> {
        let wrap = |problem| ScenarioFileError {
            origin: origin.to_string(),
            problem,
        };
        crate::limits::check_text_size(text, origin)?;
        let mut scenario: Scenario =
            serde_path_to_error::deserialize(toml::Deserializer::new(text))
                .map_err(|e| wrap(ScenarioError::Syntax(one_line(&e, text))))?;
        // In id order (as resolved), so that looking a robot up is a bisection.
        scenario.robots.sort_by_key(|r| r.id);
        scenario.validate().map_err(wrap)?;
        Ok(scenario.resolved())
    }

    /// The scenario as TOML, every default filled in.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Fills in what defaults to generated values: friction and controller names.
    pub fn resolved(mut self) -> Self {
        let seed = self.friction_seed;
        for r in &mut self.robots {
            r.friction
                .get_or_insert_with(|| generated_friction(seed, r.id));
            r.controller
                .get_or_insert_with(|| ControllerSpec::named(crate::laws::LAWS[0].name));
        }
        self.robots.sort_by_key(|r| r.id);
        self
    }

    /// Number of the last tick `K = round(T / h)`; `None` for an unbounded run.
    pub fn last_tick(&self) -> Option<u64> {
        self.duration
            .is_finite()
            .then(|| (self.duration / self.step).round() as u64)
    }

    /// What the plant process needs of this scenario: the physics. The scenario must be resolved.
    pub fn plant_config(&self) -> PlantConfig {
        PlantConfig {
            step: self.step,
            last_tick: self.last_tick(),
            params: self.plant,
            robots: self
                .robots
                .iter()
                .map(|r| PlantRobotConfig {
                    id: r.id,
                    pose: r.pose.to_pose(),
                    friction: r.friction.expect("a resolved scenario has every friction"),
                    slot: r.slot(),
                })
                .collect(),
        }
    }

    /// Whether a robot runs a built-in law that can raise warnings (the run keeps
    /// `warnings.csv`).
    pub fn may_warn(&self) -> bool {
        self.robots.iter().any(|r| {
            r.controller
                .as_ref()
                .is_some_and(|c| crate::laws::law(&c.law).is_some_and(|l| l.warns))
        })
    }

    /// The robot of id `id`. Found by bisection when the robots are in id order (as every
    /// loaded, resolved or generated scenario holds them: a law that walks a chain of 4096
    /// leaders looks each up in a few steps), else by a scan.
    pub fn robot(&self, id: u32) -> Option<&RobotSpec> {
        match self.robots.binary_search_by_key(&id, |r| r.id) {
            Ok(i) if self.robots[i].id == id => Some(&self.robots[i]),
            _ => self.robots.iter().find(|r| r.id == id),
        }
    }

    /// Ids of the robots that follow `id`.
    pub fn followers_of(&self, id: u32) -> impl Iterator<Item = u32> + '_ {
        self.robots
            .iter()
            .filter(move |r| r.leader == Some(id))
            .map(|r| r.id)
    }

    /// Checks every rule of a scenario; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.check_sizes()?;
        // TOML integers are signed: a larger number could not be written to scenario.toml.
        for (field, value) in [
            ("friction_seed", self.friction_seed),
            ("link.seed", self.link.seed),
            ("link.delay_ticks", self.link.delay_ticks),
        ] {
            if value > i64::MAX as u64 {
                return Err(ScenarioError::OutOfRange {
                    field: field.into(),
                    rule: "<= 9223372036854775807 (a TOML integer)",
                    value: value as f64,
                });
            }
        }
        check_finite(self)?;
        let positive = |field: &str, value: f64| {
            if value > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::OutOfRange {
                    field: field.to_string(),
                    rule: "> 0",
                    value,
                })
            }
        };
        positive("step", self.step)?;
        positive("duration", self.duration)?;
        if self.duration.is_finite() && self.duration / self.step > MAX_TICKS as f64 {
            return Err(ScenarioError::OutOfRange {
                field: "duration".into(),
                rule: "at most 2^53 steps (beyond, t_k = k h can no longer tell ticks apart)",
                value: self.duration,
            });
        }
        if let Some(k) = self.last_tick() {
            let back = k as f64 * self.step;
            if k == 0 || (back - self.duration).abs() > 1e-9 * self.duration.max(1.0) {
                return Err(ScenarioError::StepDoesNotDivide {
                    step: self.step,
                    duration: self.duration,
                });
            }
        }
        let b = &self.plant.body;
        for (field, value) in [
            ("plant.body.wheel_spacing", b.wheel_spacing),
            ("plant.body.wheel_radius", b.wheel_radius),
            ("plant.body.front_offset", b.front_offset),
            ("plant.body.gear_ratio", b.gear_ratio),
            ("plant.body.armature_resistance", b.armature_resistance),
            ("plant.body.back_emf_constant", b.back_emf_constant),
            ("plant.body.torque_constant", b.torque_constant),
            ("plant.body.mass", b.mass),
            ("plant.body.inertia", b.inertia),
            ("rbf.width", self.rbf.width),
            ("leader_gains.k2", self.leader_gains.k2),
            ("plant.sanity.max_voltage", self.plant.sanity.max_voltage),
            ("plant.sanity.max_speed", self.plant.sanity.max_speed),
            (
                "plant.sanity.max_turn_rate",
                self.plant.sanity.max_turn_rate,
            ),
            ("plant.sanity.max_distance", self.plant.sanity.max_distance),
        ] {
            positive(field, value)?;
        }
        positive(
            "plant.body.inertia - mass * front_offset^2",
            b.inertia - b.mass * b.front_offset * b.front_offset,
        )?;
        if plant::ActuatorModel::try_new(b).is_none() {
            return Err(ScenarioError::DegenerateBody {
                constants: format!(
                    "wheel_spacing {}, wheel_radius {}, gear_ratio {}, armature_resistance {}, back_emf_constant {}, torque_constant {}",
                    b.wheel_spacing,
                    b.wheel_radius,
                    b.gear_ratio,
                    b.armature_resistance,
                    b.back_emf_constant,
                    b.torque_constant
                ),
            });
        }
        let at_least_zero = |field: &str, value: f64| {
            if value >= 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::OutOfRange {
                    field: field.to_string(),
                    rule: ">= 0",
                    value,
                })
            }
        };
        for (field, value) in [
            ("leader_gains.eta1", self.leader_gains.eta1),
            ("leader_gains.eta2", self.leader_gains.eta2),
            ("leader_gains.eta3", self.leader_gains.eta3),
            ("follower_gains.eta1", self.follower_gains.eta1),
            ("follower_gains.eta2", self.follower_gains.eta2),
            ("follower_gains.eta3", self.follower_gains.eta3),
        ] {
            // A negative adaptation rate unlearns: the estimates run away from the error.
            at_least_zero(field, value)?;
        }
        if self.rbf.centre_min > self.rbf.centre_max {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.centre_min".into(),
                rule: "<= rbf.centre_max",
                value: self.rbf.centre_min,
            });
        }
        if let Some(lc) = self.plant.load_change {
            at_least_zero("plant.load_change.at", lc.at)?;
            positive("plant.load_change.mass", lc.mass)?;
            positive(
                "plant.load_change.inertia - mass * front_offset^2",
                lc.inertia - lc.mass * b.front_offset * b.front_offset,
            )?;
        }
        if self.rbf.units == 0 {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.units".into(),
                rule: ">= 1",
                value: 0.0,
            });
        }
        let p = self.link.drop_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(ScenarioError::OutOfRange {
                field: "link.drop_probability".into(),
                rule: "in [0, 1]",
                value: p,
            });
        }
        if self.rbf.units > MAX_RBF_UNITS {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.units".into(),
                rule: "<= 10000",
                value: self.rbf.units as f64,
            });
        }
        if let Some(limit) = self.control.voltage_limit {
            positive("control.voltage_limit", limit)?;
        }
        for (field, schedule) in self.reference.schedules() {
            check_schedule(field, schedule)?;
        }
        self.validate_robots()
    }

    /// The bounds of [`crate::limits`]: robots, then strings; first, so that nothing costly
    /// runs on a scenario beyond them.
    fn check_sizes(&self) -> Result<(), ScenarioError> {
        use crate::limits::{check_string, check_value_strings, MAX_NAME_BYTES, MAX_STRING_BYTES};
        crate::limits::check_robot_count(self.robots.len())?;
        check_string(|| "name".into(), &self.name, MAX_NAME_BYTES)?;
        for r in &self.robots {
            if let Some(c) = &r.controller {
                check_string(
                    || format!("robot {}: controller", r.id),
                    &c.law,
                    MAX_NAME_BYTES,
                )?;
                for (k, v) in &c.params {
                    let at = || format!("robot {}: controller.{k}", r.id);
                    check_string(
                        || format!("robot {}: controller: a key", r.id),
                        k,
                        MAX_NAME_BYTES,
                    )?;
                    check_value_strings(&at(), v)?;
                }
            }
            if let Some(a) = &r.agent {
                for (i, word) in a.command.iter().enumerate() {
                    check_string(
                        || format!("robot {}: agent.command[{i}]", r.id),
                        word,
                        MAX_STRING_BYTES,
                    )?;
                }
                for (k, v) in &a.env {
                    check_string(
                        || format!("robot {}: agent.env: a key", r.id),
                        k,
                        MAX_STRING_BYTES,
                    )?;
                    check_string(
                        || format!("robot {}: agent.env.{k}", r.id),
                        v,
                        MAX_STRING_BYTES,
                    )?;
                }
            }
        }
        Ok(())
    }

    fn validate_robots(&self) -> Result<(), ScenarioError> {
        if self.robots.is_empty() {
            return Err(ScenarioError::NoRobots);
        }
        let mut leaders = BTreeMap::new();
        for r in &self.robots {
            if r.id > MAX_ROBOT_ID {
                return Err(ScenarioError::IdTooLarge {
                    id: r.id,
                    max: MAX_ROBOT_ID,
                });
            }
            if leaders.insert(r.id, r.leader).is_some() {
                return Err(ScenarioError::DuplicateId { id: r.id });
            }
        }
        let known = IdList(leaders.keys().copied().collect());
        for r in &self.robots {
            match &r.agent {
                Some(a) if a.command.is_empty() && a.program.is_none() => {
                    return Err(ScenarioError::Controller {
                        robot: r.id,
                        problem: "`agent` needs `command = [...]` (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"]) or, on another host, `program = \"NAME\"`".into(),
                    });
                }
                Some(a) if a.command.first().is_some_and(|p| p.is_empty()) => {
                    return Err(ScenarioError::Controller {
                        robot: r.id,
                        problem: "`agent.command` needs a program (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"])".into(),
                    });
                }
                Some(crate::AgentCommand {
                    program: Some(p), ..
                }) if !program_name_ok(p) => {
                    return Err(ScenarioError::Controller {
                        robot: r.id,
                        problem: format!("`agent.program = {p:?}` is not a program name: use 1 to 32 letters, digits, `-` or `_`"),
                    });
                }
                // Its own process builds and checks its law.
                Some(_) => {}
                None => {
                    if let Err(problem) = crate::laws::try_build_controller(self, r) {
                        return Err(ScenarioError::Controller {
                            robot: r.id,
                            problem,
                        });
                    }
                }
            }
            match r.leader {
                Some(l) if l == r.id => return Err(ScenarioError::FollowsItself { robot: r.id }),
                Some(l) if !leaders.contains_key(&l) => {
                    return Err(ScenarioError::UnknownLeader {
                        robot: r.id,
                        leader: l,
                        known: known.clone(),
                    })
                }
                Some(_) => {
                    if r.separation.is_none() {
                        return Err(ScenarioError::MissingFollowerField {
                            robot: r.id,
                            field: "separation",
                        });
                    }
                    if r.bearing_deg.is_none() {
                        return Err(ScenarioError::MissingFollowerField {
                            robot: r.id,
                            field: "bearing_deg",
                        });
                    }
                }
                None => {
                    for (field, set) in [
                        ("separation", r.separation.is_some()),
                        ("bearing_deg", r.bearing_deg.is_some()),
                    ] {
                        if set {
                            return Err(ScenarioError::FieldWithoutLeader { robot: r.id, field });
                        }
                    }
                }
            }
        }
        for r in &self.robots {
            let slot = r.separation.zip(r.bearing_deg);
            check_start(&self.plant.sanity, Some(&r.pose), slot).map_err(|problem| {
                ScenarioError::BadStart {
                    robot: r.id,
                    problem,
                }
            })?;
        }
        if leaders.values().all(Option::is_some) {
            return Err(ScenarioError::NoLeaderlessRobot);
        }
        // Walk up from every robot; a walk that revisits a robot has found a cycle. A walk stops
        // at a robot an earlier walk found to reach a root (each robot is walked through once: a
        // column of 4096 robots is not walked 4096 times).
        let mut rooted = BTreeSet::new();
        for &start in leaders.keys() {
            let mut path = vec![start];
            let mut seen = BTreeSet::from([start]);
            let mut at = start;
            while let Some(Some(next)) = leaders.get(&at) {
                if rooted.contains(next) {
                    break;
                }
                path.push(*next);
                if !seen.insert(*next) {
                    let from = path.iter().position(|id| id == next).unwrap_or(0);
                    return Err(ScenarioError::LeaderCycle(Cycle(path[from..].to_vec())));
                }
                at = *next;
            }
            rooted.extend(path);
        }
        Ok(())
    }
}

/// A number for a message: as written for everyday magnitudes, in exponent form beyond (a
/// separation of `1e300`, not three hundred digits).
pub fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-6..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A robot's pose or slot that the plant cannot simulate, named by its scenario key (angles in
/// degrees, as the file and the flags give them).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct StartError {
    /// The key: `pose`, `pose.x`, `pose.theta_deg`, `separation`, `bearing_deg`.
    pub field: &'static str,
    /// The rule broken, with the value found.
    pub problem: String,
}

/// Checks the numbers a robot starts with, its pose and (for a follower) its
/// `(separation, bearing_deg)`, against the plant's sanity bounds `sanity`
/// ([`plant::SanityLimits::check_start`]): the one check of a scenario's robots and of a
/// follower that joins a running simulation (`add-follower`, whose pose may be left to the
/// plant), so that neither can start what the plant would stop at once or run silently wrong.
/// Whether the leader exists is the caller's to check.
pub fn check_start(
    sanity: &plant::SanityLimits,
    pose: Option<&PoseSpec>,
    slot: Option<(f64, f64)>,
) -> Result<(), StartError> {
    use plant::{BadStart, StartField};
    let spec = (pose.copied(), slot);
    let pose = pose.map(PoseSpec::to_pose);
    let slot = slot.map(|(separation, bearing_deg)| Slot {
        leader: 0,
        separation,
        bearing: bearing_deg.to_radians(),
    });
    let key = |f: StartField| match f {
        StartField::X => "pose.x",
        StartField::Y => "pose.y",
        StartField::Theta => "pose.theta_deg",
        StartField::Separation => "separation",
        StartField::Bearing => "bearing_deg",
    };
    // Angles in the degrees they were given in.
    let given = |f: StartField, v: f64| match (f, spec) {
        (StartField::Theta, (Some(p), _)) => p.theta_deg,
        (StartField::Bearing, (_, Some((_, bearing_deg)))) => bearing_deg,
        _ => v,
    };
    let max_deg = plant::sanity::MAX_START_ANGLE.to_degrees().round();
    sanity
        .check_start(pose.as_ref(), slot.as_ref())
        .map_err(|bad| match bad {
            BadStart::NotFinite { field, value } => StartError {
                field: key(field),
                problem: format!(
                    "must be a finite number (got {})",
                    shown(given(field, value))
                ),
            },
            BadStart::TooFar { x, y, bound } => StartError {
                field: "pose",
                problem: format!(
                    "({}, {}) is {:e} m from the origin, beyond the sanity bound of {bound:e} m (plant.sanity.max_distance)",
                    shown(x),
                    shown(y),
                    x.hypot(y)
                ),
            },
            BadStart::Separation { value, bound } => StartError {
                field: "separation",
                problem: format!(
                    "must be in (0, {bound:e}] m, the sanity bound plant.sanity.max_distance (got {})",
                    shown(value)
                ),
            },
            BadStart::Angle { field, value } => StartError {
                field: key(field),
                problem: format!(
                    "must be within ±{max_deg} deg, 100 turns (got {})",
                    shown(given(field, value))
                ),
            },
        })
}

/// Every float of the scenario must be finite, except an unbounded `duration`.
fn check_finite(s: &Scenario) -> Result<(), ScenarioError> {
    fn walk(v: &toml::Value, path: &str) -> Result<(), ScenarioError> {
        match v {
            toml::Value::Float(f)
                if !(f.is_finite() || path == "duration" && *f == f64::INFINITY) =>
            {
                Err(ScenarioError::NonFinite {
                    field: path.to_string(),
                    value: *f,
                })
            }
            toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                walk(v, &p)
            }),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .try_for_each(|(i, v)| walk(v, &format!("{path}[{i}]"))),
            _ => Ok(()),
        }
    }
    let value = toml::Value::try_from(s).map_err(|e| ScenarioError::Syntax(e.to_string()))?;
    walk(&value, "")
}

fn check_schedule(
    field: &'static str,
    s: &[agents::reference::Piece],
) -> Result<(), ScenarioError> {
    let bad = |problem: String| Err(ScenarioError::BadSchedule { field, problem });
    let Some(last) = s.last() else {
        return bad("needs at least one piece".into());
    };
    if last.until.is_some() {
        return bad("the last piece must have no `until` (it holds to the end)".into());
    }
    let mut prev = f64::NEG_INFINITY;
    for (i, p) in s[..s.len() - 1].iter().enumerate() {
        match p.until {
            None => return bad(format!("piece {i} has no `until` but is not the last")),
            Some(u) if u <= prev => {
                return bad(format!(
                    "piece {i}: `until` = {u} s is not after the previous piece's {prev} s"
                ))
            }
            Some(u) => prev = u,
        }
    }
    Ok(())
}

/// A TOML error on one line: the dotted path of the field it is about, the message, then where
/// it is in the file.
fn one_line(e: &serde_path_to_error::Error<toml::de::Error>, text: &str) -> String {
    let inner = e.inner();
    let msg = inner.message().trim();
    let path = e.path().to_string();
    let field = match (path.as_str(), inner.span()) {
        // A parse error (before serde saw a field): the key on the line, if there is one.
        ("" | ".", Some(span)) => key_before(text, span.start)
            .filter(|k| !msg.contains(&format!("`{k}`")))
            .map_or(String::new(), |k| format!("`{k}`: ")),
        ("" | ".", None) => String::new(),
        (p, _) => format!("{p}: "),
    };
    match inner.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            let line_start = text[..span.start.min(text.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            let column = text[line_start..span.start.min(text.len())].chars().count() + 1;
            format!("{field}{msg} (at line {line}, column {column})")
        }
        None => format!("{field}{msg}"),
    }
}

/// The key whose value starts at byte `at` of `text`: the bare key before the nearest `=` on
/// the same line, left of `at`.
fn key_before(text: &str, at: usize) -> Option<&str> {
    let at = (0..=at.min(text.len()))
        .rev()
        .find(|i| text.is_char_boundary(*i))?;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let left = &text[line_start..at];
    let key = left[..left.rfind('=')?].trim_end();
    let start = key
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |i| i + 1);
    Some(&key[start..]).filter(|k| !k.is_empty())
}

/// The friction of a robot without a `friction` table: `mu1..mu4` uniform on `[0, 1)`, drawn
/// from SplitMix64 seeded with `seed ^ (id * 0x9E37_79B9_7F4A_7C15)` (SPEC section 1).
///
/// SplitMix64 (Steele, Lea, Flood 2014) is written out here rather than taken from a crate so
/// that the draw can never change under a dependency upgrade: a scenario reproduces forever.
pub fn generated_friction(seed: u64, id: u32) -> Friction {
    let mut state = seed ^ (id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    };
    Friction {
        mu1: next(),
        mu2: next(),
        mu3: next(),
        mu4: next(),
    }
}

/// Whether `name` can name a program a host declares: 1 to 32 ASCII letters, digits, `-` or
/// `_` (as `bus_types::orchestrator_to_host::check_program_name`, which this crate cannot depend on).
fn program_name_ok(name: &str) -> bool {
    (1..=32).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_'))
}

/// Why [`read_bounded`] could not read a file.
enum Read {
    /// It cannot be read.
    Io(std::io::Error),
    /// It is larger than a scenario may be.
    Limit(ScenarioFileError),
}

/// The text of the scenario file at `path`: its size is checked (`stat`) before it is read, and
/// no more than [`crate::limits::MAX_SCENARIO_BYTES`] are read (a file that grows, or a device
/// without a size, is refused at the limit too).
fn read_bounded(path: &Path, origin: &str) -> Result<String, Read> {
    use std::io::Read as _;
    let max = crate::limits::MAX_SCENARIO_BYTES;
    let file = std::fs::File::open(path).map_err(Read::Io)?;
    let len = file.metadata().map_err(Read::Io)?.len();
    crate::limits::check_len(len, origin).map_err(Read::Limit)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(Read::Io)?;
    if bytes.len() as u64 > max {
        return Err(Read::Limit(ScenarioFileError {
            origin: origin.to_string(),
            problem: ScenarioError::Syntax(format!(
                "the file holds more than the {max} bytes ({} MiB) a scenario may have (read up to there: it said its size was {len} bytes)",
                max >> 20
            )),
        }));
    }
    String::from_utf8(bytes).map_err(|e| {
        Read::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("it is not UTF-8 text: {e}"),
        ))
    })
}
