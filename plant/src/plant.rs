//! All robot bodies of a run, keyed by robot id, and each follower's slot: the physics every
//! runner of the tick core shares.

use nalgebra::Vector2;
use rayon::prelude::*;

use crate::body::{Body, Pose};
use crate::parallel;
use crate::params::{ActuatorModel, Friction, PlantParams};
use crate::sensors::{FormationError, LeaderSensing, OwnMeasurement};

/// A follower's slot: its leader and its desired separation `l_d` and bearing `psi_d` in the
/// leader's frame (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slot {
    /// Robot id of the leader `i`.
    pub leader: u32,
    /// Desired separation `l_d`, in m.
    pub separation: f64,
    /// Desired bearing `psi_d`, in rad.
    pub bearing: f64,
}

/// One robot of the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantRobot {
    /// The body.
    pub body: Body,
    /// Its slot, for a follower.
    pub slot: Option<Slot>,
}

/// Everything a robot measures at one tick (docs/model.md §1, Sensors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Own pose and velocities.
    pub own: OwnMeasurement,
    /// Separation and bearing to the leader, for a follower.
    pub sensed: Option<LeaderSensing>,
}

/// The bodies of every active robot.
///
/// Robots do not interact physically, so the order in which they are integrated does not matter.
#[derive(Clone, Debug)]
pub struct Plant {
    params: PlantParams,
    model: ActuatorModel,
    robots: Vec<Option<PlantRobot>>,
    /// Ids of the robots in `robots`, ascending.
    ids: Vec<u32>,
}

impl Plant {
    /// A plant with no robots yet.
    pub fn new(params: PlantParams) -> Self {
        Self {
            model: ActuatorModel::new(&params.body),
            params,
            robots: Vec::new(),
            ids: Vec::new(),
        }
    }

    /// The parameters the plant integrates with.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Adds robot `id` at rest at `pose`; replaces a robot of the same id.
    pub fn add_robot(&mut self, id: u32, pose: Pose, friction: Friction, slot: Option<Slot>) {
        let i = id as usize;
        if self.robots.len() <= i {
            self.robots.resize(i + 1, None);
        }
        self.robots[i] = Some(PlantRobot {
            body: Body::at_rest(pose, friction),
            slot,
        });
        if let Err(at) = self.ids.binary_search(&id) {
            self.ids.insert(at, id);
        }
    }

    /// Removes robot `id`; returns whether it was there.
    pub fn remove_robot(&mut self, id: u32) -> bool {
        self.ids.retain(|i| *i != id);
        self.robots
            .get_mut(id as usize)
            .and_then(Option::take)
            .is_some()
    }

    /// Gives robot `id` a new slot.
    pub fn set_slot(&mut self, id: u32, slot: Option<Slot>) {
        if let Some(Some(r)) = self.robots.get_mut(id as usize) {
            r.slot = slot;
        }
    }

    /// Robot `id`, if active.
    pub fn robot(&self, id: u32) -> Option<&PlantRobot> {
        self.robots.get(id as usize).and_then(Option::as_ref)
    }

    /// Ids of the active robots, ascending.
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// The leader of robot `id`, if it is an active follower.
    pub fn leader_of(&self, id: u32) -> Option<u32> {
        self.robot(id)?.slot.map(|s| s.leader)
    }

    /// The active robots whose leader is `id`, ascending.
    pub fn followers_of(&self, id: u32) -> impl Iterator<Item = u32> + '_ {
        self.ids
            .iter()
            .copied()
            .filter(move |f| self.leader_of(*f) == Some(id))
    }

    /// What robot `id` measures now; `None` if it is not active.
    ///
    /// A follower whose leader is not active senses nothing.
    pub fn measure(&self, id: u32) -> Option<Measurement> {
        let robot = self.robot(id)?;
        let sensed = robot.slot.and_then(|slot| {
            let leader = self.robot(slot.leader)?;
            Some(LeaderSensing::between(
                &robot.body,
                &leader.body,
                self.params.body.front_offset,
            ))
        });
        Some(Measurement {
            own: OwnMeasurement::of(&robot.body),
            sensed,
        })
    }

    /// The formation error of robot `id` against its slot (docs/model.md §8); `None` for a robot
    /// without a leader.
    pub fn formation_error(&self, id: u32, measurement: &Measurement) -> Option<FormationError> {
        let slot = self.robot(id)?.slot?;
        let sensed = measurement.sensed?;
        Some(FormationError::new(&sensed, slot.separation, slot.bearing))
    }

    /// Checks every active robot's state at tick `tick`; the fault of the lowest id, if any
    /// (see [`crate::sanity`]; on every thread in a large run, [`crate::parallel`]).
    pub fn check_states(&self, tick: u64) -> Result<(), crate::sanity::NumericalFault> {
        let check = |(i, r): (usize, &Option<PlantRobot>)| match r {
            Some(r) => self
                .params
                .sanity
                .check_state(i as u32, tick, &r.body.state)
                .err(),
            None => None,
        };
        let fault = if parallel::is_parallel(self.ids.len()) {
            self.robots.par_iter().enumerate().find_map_first(check)
        } else {
            self.robots.iter().enumerate().find_map(check)
        };
        fault.map_or(Ok(()), Err)
    }

    /// Checks the voltages robot `id`'s controller gave for tick `tick`.
    pub fn check_voltages(
        &self,
        id: u32,
        tick: u64,
        u: [f64; 2],
    ) -> Result<(), crate::sanity::NumericalFault> {
        self.params.sanity.check_voltages(id, tick, u)
    }

    /// Integrates every active robot over `[t_k, t_k + h]`; `u(id)` gives robot `id`'s voltages
    /// (on every thread in a large run, [`crate::parallel`]: each body's step is its own).
    pub fn step(&mut self, t_k: f64, h: f64, u: impl Fn(u32) -> Vector2<f64> + Sync) {
        let (params, model) = (&self.params, &self.model);
        let step = |(i, slot): (usize, &mut Option<PlantRobot>)| {
            if let Some(r) = slot {
                r.body.step(t_k, h, u(i as u32), params, model);
            }
        };
        if parallel::is_parallel(self.ids.len()) {
            self.robots.par_iter_mut().enumerate().for_each(step);
        } else {
            self.robots.iter_mut().enumerate().for_each(step);
        }
    }
}
