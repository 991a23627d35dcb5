//! The scenario model: one run as a scenario file describes it, its robots and their poses, and
//! what the plant needs of it.
//!
//! Units: lengths in m, times in s, speeds in m/s, turn rates in rad/s. Angles whose key ends in
//! `_deg` (bearings, initial headings, reference headings) are in **degrees** in the file; every
//! other angle is in radians. The defaults are the paper's (docs/model.md §1-6), written once, in
//! the `Default` impls of the parameter types.

use plant::{Friction, PlantConfig, PlantParams, PlantRobotConfig, Pose, Slot};
use serde::{Deserialize, Serialize};

use crate::control::{AgentCommand, ControllerSpec};

use agents::follower::FollowerGains;
use agents::leader::LeaderGains;
use agents::rbf::RbfSettings;
use agents::reference::ReferenceSpec;

/// Largest robot id a scenario may use (ids index the plant's tables).
pub const MAX_ROBOT_ID: u32 = 9999;

/// One simulation run, as a scenario file describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, for humans and the logs.
    pub name: String,
    /// Duration `T`, in s; `inf` runs until stopped.
    pub duration: f64,
    /// Step `h`, in s. Default 0.001 (docs/model.md §1 **[choice]**).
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
    /// Groups of robots whose controllers run in one agent process each (`spawn`); every other
    /// robot runs in a process of its own (or `spawn --robots-per-agent` to one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<GroupSpec>,
}

/// A group of the scenario's robots whose controllers one agent process runs (`[[groups]]`):
/// the built-in `agent`, or the group's own program, started with `--robot ID` once per robot.
/// A robot is in at most one group; a group runs on the plant's host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSpec {
    /// The ids of its robots, each a robot of the scenario.
    pub robots: Vec<u32>,
    /// The process that runs the group instead of the built-in `agent`: a command line (see
    /// [`AgentCommand`]); each of its robots gets it as its `agent` once resolved. Only `spawn`
    /// can run it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<AgentCommand>,
}

fn default_step() -> f64 {
    0.001
}

/// Switches of the controllers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSettings {
    /// Use the RBF estimate `f_hat` and robust term `rho_hat` in `u`. Default true; false is the
    /// "no NN" ablation of docs/model.md §7.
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
    /// Friction; drawn from the seeded generator when absent (see [`crate::generated_friction`]).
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
    /// A robot that joins a running simulation as a follower of `leader` at `separation` m and
    /// `bearing_deg` degrees: no pose of its own (the plant holds the body), the default law.
    pub fn joiner(id: u32, leader: u32, separation: f64, bearing_deg: f64) -> Self {
        Self {
            id,
            leader: Some(leader),
            separation: Some(separation),
            bearing_deg: Some(bearing_deg),
            pose: PoseSpec {
                x: 0.0,
                y: 0.0,
                theta_deg: 0.0,
            },
            friction: None,
            controller: None,
            agent: None,
        }
    }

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

impl Scenario {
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

    /// The robot of id `id`. Found by bisection when the robots are in id order (as every
    /// loaded, resolved or generated scenario holds them: a law that walks a chain of 4096
    /// leaders looks each up in a few steps), else by a scan.
    pub fn robot(&self, id: u32) -> Option<&RobotSpec> {
        match self.robots.binary_search_by_key(&id, |r| r.id) {
            Ok(i) if self.robots[i].id == id => Some(&self.robots[i]),
            _ => self.robots.iter().find(|r| r.id == id),
        }
    }

    /// The named group robot `id` is in (`[[groups]]`), with its index in the file.
    pub fn group_of(&self, id: u32) -> Option<(usize, &GroupSpec)> {
        self.groups
            .iter()
            .enumerate()
            .find(|(_, g)| g.robots.contains(&id))
    }

    /// Ids of the robots that follow `id`.
    pub fn followers_of(&self, id: u32) -> impl Iterator<Item = u32> + '_ {
        self.robots
            .iter()
            .filter(move |r| r.leader == Some(id))
            .map(|r| r.id)
    }
}
