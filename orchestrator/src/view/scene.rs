//! What the page draws, in the JSON the server sends: the run's description ([`Meta`]) and one
//! [`Snapshot`] per shown tick, built from a finished run's logs (replay) or from the plant's
//! measurement frames (live). The page does no formation maths: each follower's desired slot
//! and, in live mode, its errors are worked out here, with the plant's own formulas.
//!
//! A swarm's snapshot stays small (see [`Snapshot`]'s JSON): the robots go as columns, not as
//! one object each; beyond [`EXACT_MAX`] robots their positions are rounded to 1 mm and their
//! headings to 1e-4 rad; beyond [`AGGREGATE_ABOVE`] followers their errors go as a [`Spread`]
//! per tick (median, 5 and 95 %, worst), which the page charts instead of a line per robot.

use std::collections::BTreeMap;

use agents::reference::{ReferencePose, ReferenceSpec};
use lockstep::log::{MembershipEvent, MembershipRow};
use plant::{wrap, Slot};
use scenario::Scenario;
use serde::{Serialize, Serializer};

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

/// Most followers whose errors a snapshot carries one by one (the page draws a line each);
/// beyond, it carries their [`Spread`] only.
pub const AGGREGATE_ABOVE: usize = 16;

/// Most robots whose numbers a snapshot carries exactly as logged (shortest round-trip form);
/// beyond, positions and slots are rounded to 1 mm and headings to 1e-4 rad, well under a
/// pixel of any drawing of so many robots.
pub const EXACT_MAX: usize = 64;

/// One robot at one tick.
#[derive(Debug, Clone, PartialEq)]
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
///
/// Its JSON (what the page reads) is by columns: `tick`, `t`, `reference`, `exact` (whether
/// the numbers are as logged, see [`EXACT_MAX`]), `id`, `x`, `y`, `theta`, `leader` (an id or
/// `null`), `slot` (`[x, y]` or `null`), one entry per robot in the order of `robots`; with
/// followers, `spread` (`{followers, sep, bearing}`, each a [`Spread`]) and, for at most
/// [`AGGREGATE_ABOVE`] followers, `errors` (`{id, sep, bearing}`, one entry per follower);
/// then `tps`, `realtime` and `ended`.
#[derive(Debug, Clone, PartialEq)]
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

/// The followers' errors at one tick, as the page charts them for a swarm: `sep_err` or
/// `bearing_err` (docs/model.md §8) over the followers that have one.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    /// The median.
    pub median: f64,
    /// The 5th percentile (linear between order statistics).
    pub p5: f64,
    /// The 95th percentile.
    pub p95: f64,
    /// The error of the worst follower, the one with the largest `|error|` (signed).
    pub worst: f64,
    /// That follower's id (the smallest of a tie).
    pub worst_id: u32,
}

impl Spread {
    /// The spread of `(id, error)`s; `None` when there are none (or one is not finite).
    pub fn of(errors: impl Iterator<Item = (u32, f64)>) -> Option<Self> {
        let mut worst: Option<(u32, f64)> = None;
        let mut values = Vec::new();
        for (id, e) in errors {
            if !e.is_finite() {
                return None;
            }
            values.push(e);
            if worst.is_none_or(|(wid, w)| e.abs() > w.abs() || (e.abs() == w.abs() && id < wid)) {
                worst = Some((id, e));
            }
        }
        let (worst_id, worst) = worst?;
        values.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let h = p * (values.len() - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(values.len() - 1);
            values[lo] + (h - lo as f64) * (values[hi] - values[lo])
        };
        Some(Self {
            median: q(0.5),
            p5: q(0.05),
            p95: q(0.95),
            worst,
            worst_id,
        })
    }
}

/// A snapshot as the page reads it: by columns (see [`Snapshot`]).
#[derive(Serialize)]
struct Wire {
    tick: u64,
    t: f64,
    reference: Option<[f64; 3]>,
    exact: bool,
    id: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Vec<f64>,
    leader: Vec<Option<u32>>,
    slot: Vec<Option<[f64; 2]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    spread: Option<WireSpread>,
    #[serde(skip_serializing_if = "Option::is_none")]
    errors: Option<WireErrors>,
    tps: Option<f64>,
    realtime: Option<f64>,
    ended: bool,
}

#[derive(Serialize)]
struct WireSpread {
    followers: usize,
    sep: Spread,
    bearing: Spread,
}

#[derive(Serialize)]
struct WireErrors {
    id: Vec<u32>,
    sep: Vec<f64>,
    bearing: Vec<f64>,
}

impl Serialize for Snapshot {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let exact = self.robots.len() <= EXACT_MAX;
        let round = |v: f64, k: f64| if exact { v } else { (v * k).round() / k };
        let m = |v: f64| round(v, 1e3);
        let rad = |v: f64| round(v, 1e4);
        let followers: Vec<(u32, f64, f64)> = self
            .robots
            .iter()
            .filter_map(|r| Some((r.id, r.sep_err?, r.bearing_err?)))
            .collect();
        let spread = Spread::of(followers.iter().map(|f| (f.0, f.1)))
            .zip(Spread::of(followers.iter().map(|f| (f.0, f.2))))
            .map(|(sep, bearing)| WireSpread {
                followers: followers.len(),
                sep,
                bearing,
            });
        let errors =
            (!followers.is_empty() && followers.len() <= AGGREGATE_ABOVE).then(|| WireErrors {
                id: followers.iter().map(|f| f.0).collect(),
                sep: followers.iter().map(|f| f.1).collect(),
                bearing: followers.iter().map(|f| f.2).collect(),
            });
        let r = &self.robots;
        Wire {
            tick: self.tick,
            t: self.t,
            reference: self.reference,
            exact,
            id: r.iter().map(|r| r.id).collect(),
            x: r.iter().map(|r| m(r.x)).collect(),
            y: r.iter().map(|r| m(r.y)).collect(),
            theta: r.iter().map(|r| rad(r.theta)).collect(),
            leader: r.iter().map(|r| r.leader).collect(),
            slot: r.iter().map(|r| r.slot.map(|p| p.map(m))).collect(),
            spread,
            errors,
            tps: self.tps,
            realtime: self.realtime,
            ended: self.ended,
        }
        .serialize(s)
    }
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
    // A swarm's leaders found by id at once, not by a search of every robot for each.
    let by_id: std::collections::HashMap<u32, &Sensed> =
        sensed.iter().rev().map(|s| (s.id, s)).collect();
    sensed
        .iter()
        .map(|s| {
            let slot = slots.at(s.id, tick);
            let leader = s.leader.or(slot.map(|sl| sl.leader));
            let leader_pose = leader.and_then(|l| by_id.get(&l).copied());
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

    #[test]
    fn a_spread_has_the_median_the_percentiles_and_the_worst_follower() {
        let s =
            Spread::of([(4, 0.3), (1, -0.5), (2, 0.1), (3, 0.5), (5, 0.0)].into_iter()).unwrap();
        assert_eq!(s.median, 0.1);
        // Between order statistics: 5 % of the way from the first to the second of five.
        assert!((s.p5 - (-0.5 + 0.2 * 0.5)).abs() < 1e-12, "{s:?}");
        assert!((s.p95 - (0.3 + 0.8 * 0.2)).abs() < 1e-12, "{s:?}");
        // The largest |error|, signed; of a tie, the smaller id.
        assert_eq!((s.worst_id, s.worst), (1, -0.5));
        assert_eq!(Spread::of(std::iter::empty()), None);
        assert_eq!(Spread::of([(0, f64::NAN)].into_iter()), None);
    }

    fn swarm(n: u32) -> Snapshot {
        let robot = |id: u32| Robot {
            id,
            x: 1.0 / 3.0 + f64::from(id),
            y: -2.0 / 3.0,
            theta: 0.123_456_789,
            leader: id.checked_sub(1),
            sep_err: (id > 0).then_some(f64::from(id) * 1e-3),
            bearing_err: (id > 0).then_some(-f64::from(id) * 1e-4),
            slot: (id > 0).then_some([0.123_456, 7.0]),
        };
        Snapshot {
            tick: 7,
            t: 0.007,
            reference: None,
            robots: (0..n).map(robot).collect(),
            tps: None,
            realtime: None,
            ended: false,
        }
    }

    #[test]
    fn a_few_robots_go_exactly_with_each_followers_errors() {
        let json: serde_json::Value = serde_json::to_value(swarm(3)).unwrap();
        assert_eq!(json["exact"], true);
        assert_eq!(json["id"], serde_json::json!([0, 1, 2]));
        assert_eq!(json["x"][0].as_f64(), Some(1.0 / 3.0));
        assert_eq!(json["leader"], serde_json::json!([null, 0, 1]));
        assert_eq!(json["slot"][0], serde_json::Value::Null);
        assert_eq!(json["errors"]["id"], serde_json::json!([1, 2]));
        assert_eq!(json["spread"]["followers"], 2);
        assert_eq!(json["spread"]["sep"]["worst_id"], 2);
    }

    #[test]
    fn a_swarm_goes_rounded_with_its_followers_spread_only() {
        let json: serde_json::Value = serde_json::to_value(swarm(1000)).unwrap();
        assert_eq!(json["exact"], false);
        assert_eq!(json["x"][0].as_f64(), Some(0.333));
        assert_eq!(json["y"][999].as_f64(), Some(-0.667));
        assert_eq!(json["theta"][5].as_f64(), Some(0.1235));
        assert_eq!(json["slot"][1], serde_json::json!([0.123, 7.0]));
        assert!(json.get("errors").is_none(), "{}", json["errors"]);
        let spread = &json["spread"];
        assert_eq!(spread["followers"], 999);
        assert_eq!(spread["sep"]["median"].as_f64(), Some(0.5));
        assert_eq!(spread["sep"]["worst_id"], 999);
        assert_eq!(spread["bearing"]["worst"].as_f64(), Some(-999e-4));
        // 17 followers: a spread; 16: each one's errors.
        let json = serde_json::to_value(swarm(AGGREGATE_ABOVE as u32 + 2)).unwrap();
        assert!(json.get("errors").is_none());
        let json = serde_json::to_value(swarm(AGGREGATE_ABOVE as u32 + 1)).unwrap();
        assert_eq!(
            json["errors"]["id"].as_array().unwrap().len(),
            AGGREGATE_ABOVE
        );
        // Under 50 bytes a robot.
        let bytes = serde_json::to_string(&swarm(10_000)).unwrap().len();
        assert!(bytes < 10_000 * 50, "{bytes} bytes");
    }
}
