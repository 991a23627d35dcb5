//! What the page draws, in the JSON the server sends: the run's description ([`Meta`]) and one
//! [`Snapshot`] per shown tick, built from a finished run's logs (replay) or from the plant's
//! measurement frames (live). The page does no formation maths: each follower's desired slot
//! and, in live mode, its errors are worked out here, with the plant's own formulas.

use std::collections::BTreeMap;

use agents::reference::{ReferencePose, ReferenceSpec};
use lockstep::log::{MembershipEvent, MembershipRow};
use plant::{wrap, Slot};
use scenario::Scenario;
use serde::Serialize;

/// The run, as the page needs it once.
#[derive(Debug, Clone, Serialize)]
pub struct Meta {
    /// `replay` or `live`.
    pub mode: &'static str,
    /// The scenario's name (or the directory's, or the simulation's).
    pub name: String,
    /// The step `h`, in s (to turn ticks into time and a rate into a realtime factor).
    pub step: f64,
    /// The front-point offset `d`, in m (a follower's slot is where its front point belongs).
    pub front_offset: f64,
    /// Replay: the first and last logged ticks.
    pub first_tick: u64,
    /// Replay: the last logged tick.
    pub last_tick: u64,
    /// Replay: the frames of `/api/frames` are every `stride` ticks (and the last tick).
    pub stride: u64,
    /// Replay: the reference path `(x_r, y_r)`, decimated; live: empty (the page draws it from
    /// the frames).
    pub reference: Vec<[f64; 2]>,
    /// Live: the simulation's name.
    pub sim: Option<String>,
    /// The robots' colours, `#RRGGBB`: robot `id` is `palette[id % len]`, as in the figures
    /// ([`crate::palette`]).
    pub palette: Vec<String>,
}

/// One robot at one tick.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Robot {
    /// Robot id.
    pub id: u32,
    /// Axle midpoint `x`, in m.
    pub x: f64,
    /// Axle midpoint `y`, in m.
    pub y: f64,
    /// Heading `theta` (unwrapped), in rad.
    pub theta: f64,
    /// Its leader at this tick, if it follows one.
    pub leader: Option<u32>,
    /// `sep_err = l_d - l_ij`, in m (followers whose slot is known).
    pub sep_err: Option<f64>,
    /// `bearing_err = wrap(psi_d - psi_ij)`, in rad.
    pub bearing_err: Option<f64>,
    /// Where its front point belongs: `c_i + l_d e(theta_i + psi_d)`, in m.
    pub slot: Option<[f64; 2]>,
}

/// Everything shown at one tick.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Snapshot {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// The reference robot's pose `(x_r, y_r, theta_r)`, if the scenario is known.
    pub reference: Option<[f64; 3]>,
    /// Every robot in the run at this tick, by id.
    pub robots: Vec<Robot>,
    /// Live: ticks per second over the last second.
    pub tps: Option<f64>,
    /// Live: simulated seconds per wall second over the last second.
    pub realtime: Option<f64>,
    /// Live: the plant said the run is over.
    pub ended: bool,
}

/// Each follower's slot over the run: the scenario's, then what `membership.csv` says.
#[derive(Debug, Clone, Default)]
pub struct Slots {
    initial: BTreeMap<u32, Slot>,
    rows: Vec<MembershipRow>,
}

impl Slots {
    /// The slots of `scenario`'s robots (none without one), changed by `rows`.
    pub fn new(scenario: Option<&Scenario>, rows: Vec<MembershipRow>) -> Self {
        let initial = scenario
            .map(|s| {
                s.robots
                    .iter()
                    .filter_map(|r| Some((r.id, r.slot()?)))
                    .collect()
            })
            .unwrap_or_default();
        Self { initial, rows }
    }

    /// Replaces the membership rows (a live run's file grew).
    pub fn set_rows(&mut self, rows: Vec<MembershipRow>) {
        self.rows = rows;
    }

    /// `robot`'s slot at `tick`: that of its last join or reassignment at or before `tick`,
    /// none after it left, else the scenario's.
    pub fn at(&self, robot: u32, tick: u64) -> Option<Slot> {
        match self
            .rows
            .iter()
            .rev()
            .find(|r| r.robot == robot && r.tick <= tick)
        {
            Some(r) if r.event == MembershipEvent::Left => None,
            Some(r) => r.slot,
            None => self.initial.get(&robot).copied(),
        }
    }
}

/// The reference pose, stepped along as the ticks go (docs/model.md §2).
#[derive(Debug, Clone)]
pub struct ReferenceTrack {
    spec: ReferenceSpec,
    h: f64,
    tick: u64,
    pose: ReferencePose,
}

/// The most ticks the reference is stepped through for one pose (2.8 h of the paper's 1 ms
/// step): a log from anywhere may claim any tick.
pub const MAX_REFERENCE_TICKS: u64 = 10_000_000;

impl ReferenceTrack {
    /// The reference of `scenario`, at tick 0.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            spec: scenario.reference.clone(),
            h: scenario.step,
            tick: 0,
            pose: scenario.reference.start(),
        }
    }

    /// The pose at `tick` (stepping forward from the last one asked; back to tick 0 for an
    /// earlier tick); `None` beyond [`MAX_REFERENCE_TICKS`].
    pub fn at(&mut self, tick: u64) -> Option<[f64; 3]> {
        if tick > MAX_REFERENCE_TICKS {
            return None;
        }
        if tick < self.tick {
            self.tick = 0;
            self.pose = self.spec.start();
        }
        while self.tick < tick {
            let k = self.tick as f64;
            self.pose = self
                .spec
                .advance(self.pose, k * self.h, (k + 1.0) * self.h, self.h);
            self.tick += 1;
        }
        Some([self.pose.x, self.pose.y, self.pose.theta])
    }
}

/// One robot's pose and sensing, from whichever source.
#[derive(Debug, Clone, Copy)]
pub struct Sensed {
    /// Robot id.
    pub id: u32,
    /// `x, y, theta`, in m and rad.
    pub pose: [f64; 3],
    /// Its leader at this tick.
    pub leader: Option<u32>,
    /// The logged errors (replay), if any.
    pub errors: Option<(f64, f64)>,
    /// The sensed separation `l_ij` (m) and bearing `psi_ij` (rad) (live), if any.
    pub sensing: Option<(f64, f64)>,
}

/// The robots of one tick, with each follower's slot and errors.
pub fn robots(tick: u64, sensed: &[Sensed], slots: &Slots) -> Vec<Robot> {
    sensed
        .iter()
        .map(|s| {
            let slot = slots.at(s.id, tick);
            let leader = s.leader.or(slot.map(|sl| sl.leader));
            let leader_pose = leader.and_then(|l| sensed.iter().find(|o| o.id == l));
            let slot_point = match (slot, leader_pose) {
                (Some(sl), Some(lp)) => {
                    let a = lp.pose[2] + sl.bearing;
                    Some([
                        lp.pose[0] + sl.separation * a.cos(),
                        lp.pose[1] + sl.separation * a.sin(),
                    ])
                }
                _ => None,
            };
            let errors = s.errors.or_else(|| {
                let (l, psi) = s.sensing?;
                let sl = slot?;
                Some((sl.separation - l, wrap(sl.bearing - psi)))
            });
            Robot {
                id: s.id,
                x: s.pose[0],
                y: s.pose[1],
                theta: s.pose[2],
                leader,
                sep_err: errors.map(|e| e.0),
                bearing_err: errors.map(|e| e.1),
                slot: slot_point,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joiner_takes_its_slot_from_the_membership_rows_and_loses_it_when_it_leaves() {
        let slot = Slot {
            leader: 2,
            separation: 2.0,
            bearing: -2.0,
        };
        let row = |tick, event, slot| MembershipRow {
            tick,
            robot: 3,
            event,
            slot,
        };
        let slots = Slots::new(
            None,
            vec![
                row(10, MembershipEvent::Joined, Some(slot)),
                row(20, MembershipEvent::Left, None),
            ],
        );
        assert_eq!(slots.at(3, 9), None);
        assert_eq!(slots.at(3, 10), Some(slot));
        assert_eq!(slots.at(3, 19), Some(slot));
        assert_eq!(slots.at(3, 20), None);
    }

    #[test]
    fn a_follower_on_its_slot_has_no_error_and_its_slot_is_its_front_point() {
        let d = 0.25;
        let slot = Slot {
            leader: 0,
            separation: 2.0,
            bearing: 2.0,
        };
        let mut slots = Slots::default();
        slots.initial.insert(1, slot);
        let leader = [1.0, -1.0, 0.3];
        let theta: f64 = 0.3;
        let front = [
            leader[0] + 2.0 * (0.3f64 + 2.0).cos(),
            leader[1] + 2.0 * (0.3f64 + 2.0).sin(),
        ];
        let sensed = [
            Sensed {
                id: 0,
                pose: leader,
                leader: None,
                errors: None,
                sensing: None,
            },
            Sensed {
                id: 1,
                pose: [
                    front[0] - d * theta.cos(),
                    front[1] - d * theta.sin(),
                    theta,
                ],
                leader: Some(0),
                errors: None,
                sensing: Some((2.0, 2.0)),
            },
        ];
        let r = robots(5, &sensed, &slots);
        assert_eq!(r[0].slot, None);
        assert_eq!(r[1].sep_err, Some(0.0));
        assert_eq!(r[1].bearing_err, Some(0.0));
        let s = r[1].slot.unwrap();
        assert!((s[0] - front[0]).abs() < 1e-12 && (s[1] - front[1]).abs() < 1e-12);
    }
}
