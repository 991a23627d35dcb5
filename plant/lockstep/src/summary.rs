//! `summary.json`: per-robot error statistics of a run, computed from its trajectory rows: from
//! every tick's, whichever ticks the logs keep (`--log-every`), by the run that makes them
//! (`simulate`, or the plant process under `spawn`).
//!
//! Followers: `sep_err` and `bearing_err`. Leaders: the position error `sqrt(e1^2 + e2^2)` and
//! `|e3|`. Each over the whole run and over `t >= 2 s`, with its final value, and the largest
//! `|u|` of either motor.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::log::TrajectoryRow;
use serde::{Deserialize, Serialize};

/// Time from which the "settled" statistics are taken, in s.
pub const SETTLED_FROM: f64 = 2.0;

/// Statistics of one error signal. A window without a sample (a run shorter than 2 s for the
/// `_after_2s` ones, a leader whose law reports no errors for all) is `None`: `null` in
/// `summary.json`, `-` in the printed table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Root mean square over the whole run.
    pub rms: Option<f64>,
    /// Largest absolute value over the whole run.
    pub max_abs: Option<f64>,
    /// Root mean square over `t >= 2 s` (`None` if the run is shorter).
    pub rms_after_2s: Option<f64>,
    /// Largest absolute value over `t >= 2 s` (`None` if the run is shorter).
    pub max_abs_after_2s: Option<f64>,
    /// Value at the robot's last logged tick.
    pub final_value: Option<f64>,
}

#[derive(Clone, Copy, Debug, Default)]
struct Accumulator {
    sum_sq: f64,
    n: u64,
    max_abs: f64,
    sum_sq_late: f64,
    n_late: u64,
    max_abs_late: f64,
    last: f64,
}

impl Accumulator {
    fn push(&mut self, t: f64, x: f64) {
        self.sum_sq += x * x;
        self.n += 1;
        self.max_abs = self.max_abs.max(x.abs());
        if t >= SETTLED_FROM {
            self.sum_sq_late += x * x;
            self.n_late += 1;
            self.max_abs_late = self.max_abs_late.max(x.abs());
        }
        self.last = x;
    }

    fn stats(&self) -> ErrorStats {
        let some = |n: u64, v: f64| (n > 0).then_some(v);
        let rms = |s: f64, n: u64| some(n, (s / n as f64).sqrt());
        ErrorStats {
            rms: rms(self.sum_sq, self.n),
            max_abs: some(self.n, self.max_abs),
            rms_after_2s: rms(self.sum_sq_late, self.n_late),
            max_abs_after_2s: some(self.n_late, self.max_abs_late),
            final_value: some(self.n, self.last),
        }
    }
}

/// One robot's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    /// Robot id.
    pub id: u32,
    /// `leader` or `follower`.
    pub role: String,
    /// First logged tick (later than 0 for a robot that joined).
    pub first_tick: u64,
    /// Last logged tick.
    pub last_tick: u64,
    /// Named error statistics: `separation` (m) and `bearing` (rad) for a follower,
    /// `position` (m) and `heading` (rad) for a leader.
    pub errors: BTreeMap<String, ErrorStats>,
    /// Largest `|u_r|` or `|u_l|`, in V.
    pub max_abs_u: f64,
}

/// The whole summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Ticks logged (the largest tick + 1).
    pub ticks: u64,
    /// Per robot, by id.
    pub robots: Vec<RobotSummary>,
}

#[derive(Default)]
struct RobotAcc {
    follower: bool,
    first: Option<u64>,
    last: u64,
    a: Accumulator,
    b: Accumulator,
    max_u: f64,
}

/// Builds a [`Summary`] from rows in tick order.
#[derive(Default)]
pub struct SummaryBuilder {
    robots: BTreeMap<u32, RobotAcc>,
    ticks: u64,
}

impl SummaryBuilder {
    /// Adds one row.
    pub fn push(&mut self, row: &TrajectoryRow) {
        let acc = self.robots.entry(row.robot).or_default();
        acc.first.get_or_insert(row.tick);
        acc.last = row.tick;
        match row.formation {
            Some(f) => {
                acc.follower = true;
                acc.a.push(row.t, f.separation);
                acc.b.push(row.t, f.bearing);
            }
            // A leader's own errors, when its law reports them.
            None => {
                if let Some(e) = row.e {
                    acc.a.push(row.t, e[0].hypot(e[1]));
                    acc.b.push(row.t, e[2].abs());
                }
            }
        }
        acc.max_u = acc.max_u.max(row.u[0].abs()).max(row.u[1].abs());
        self.ticks = self.ticks.max(row.tick + 1);
    }

    /// The summary of the rows pushed so far.
    pub fn finish(&self, scenario: &str) -> Summary {
        let robots = self
            .robots
            .iter()
            .map(|(&id, acc)| {
                let (role, names) = if acc.follower {
                    ("follower", ["separation", "bearing"])
                } else {
                    ("leader", ["position", "heading"])
                };
                RobotSummary {
                    id,
                    role: role.to_string(),
                    first_tick: acc.first.unwrap_or(0),
                    last_tick: acc.last,
                    errors: BTreeMap::from([
                        (names[0].to_string(), acc.a.stats()),
                        (names[1].to_string(), acc.b.stats()),
                    ]),
                    max_abs_u: acc.max_u,
                }
            })
            .collect();
        Summary {
            scenario: scenario.to_string(),
            ticks: self.ticks,
            robots,
        }
    }
}

impl Summary {
    /// What the log holds, for messages: "ticks 0 to N" or "no tick".
    pub fn logged(&self) -> String {
        logged_ticks(self.ticks.checked_sub(1))
    }

    /// The summary as a small text table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        if self.robots.is_empty() {
            return "no tick was logged\n".to_string();
        }
        let _ = writeln!(
            s,
            "{:>5}  {:<8}  {:<15} {:>11} {:>11} {:>11} {:>11} {:>11} {:>9}",
            "robot",
            "role",
            "error",
            "rms",
            "max|.|",
            "rms t>=2s",
            "max t>=2s",
            "final",
            "max|u| V"
        );
        for r in &self.robots {
            let order: [(&str, &str); 2] = if r.role == "follower" {
                [
                    ("separation", "separation (m)"),
                    ("bearing", "bearing (rad)"),
                ]
            } else {
                [("position", "position (m)"), ("heading", "heading (rad)")]
            };
            for (i, (key, label)) in order.iter().enumerate() {
                let e = &r.errors[*key];
                let (id, role, u) = if i == 0 {
                    (
                        r.id.to_string(),
                        r.role.as_str(),
                        if r.max_abs_u.abs() < 1e6 {
                            format!("{:9.2}", r.max_abs_u)
                        } else {
                            // A diverged run's voltages would print hundreds of digits.
                            format!("{:9.3e}", r.max_abs_u)
                        },
                    )
                } else {
                    (String::new(), "", String::new())
                };
                // A window without a sample is `-`, not a 0 it never measured.
                let cell = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3e}"));
                let _ = writeln!(
                    s,
                    "{id:>5}  {role:<8}  {label:<15} {:>11} {:>11} {:>11} {:>11} {:>11} {u:>9}",
                    cell(e.rms),
                    cell(e.max_abs),
                    cell(e.rms_after_2s),
                    cell(e.max_abs_after_2s),
                    cell(e.final_value)
                );
            }
        }
        s
    }
}

/// "ticks 0 to N" for a log whose last tick is `last`, "no tick" for an empty one.
pub fn logged_ticks(last: Option<u64>) -> String {
    match last {
        Some(n) => format!("ticks 0 to {n}"),
        None => "no tick".to_string(),
    }
}
