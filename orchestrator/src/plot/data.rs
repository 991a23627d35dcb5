//! What the figures are drawn from: a run directory's logs and resolved scenario.

use std::collections::BTreeMap;
use std::path::Path;

use agents::reference::{ReferencePose, ReferenceSpec};
use anyhow::anyhow;
use lockstep::log::{
    parse_membership, read_adaptation, read_trajectory, AdaptationRow, MembershipEvent,
    TrajectoryRow,
};
use scenario::Scenario;

/// One robot's logged rows.
pub struct RobotSeries {
    /// Robot id.
    pub id: u32,
    /// Its leader at its first logged tick: from the scenario, or for a robot that joined the
    /// run, from `membership.csv`.
    pub leader: Option<u32>,
    /// Its later leaders (reassignments in `membership.csv`): from which tick, which leader.
    pub relinks: Vec<(u64, u32)>,
    /// Whether its rows carry a formation error.
    pub follower: bool,
    /// Its trajectory rows, in tick order.
    pub rows: Vec<TrajectoryRow>,
    /// Its adaptation rows, in tick order (empty without `adaptation.csv`).
    pub nn: Vec<AdaptationRow>,
}

impl RobotSeries {
    /// Its leader at tick `tick`.
    pub fn leader_at(&self, tick: u64) -> Option<u32> {
        self.relinks
            .iter()
            .rev()
            .find(|(from, _)| *from <= tick)
            .map(|(_, l)| *l)
            .or(self.leader)
    }

    /// "robot 1 (follower of 0)", "robot 3 (follower of 1, then 0)", "robot 0 (leader)".
    pub fn label(&self) -> String {
        let then: String = self
            .relinks
            .iter()
            .map(|(_, l)| format!(", then {l}"))
            .collect();
        match (self.follower, self.leader) {
            (true, Some(l)) => format!("robot {} (follower of {l}{then})", self.id),
            (true, None) => format!("robot {} (follower)", self.id),
            (false, _) => format!("robot {} (leader)", self.id),
        }
    }
}

/// A run's data for plotting.
pub struct RunData {
    /// Scenario name (or the directory name).
    pub name: String,
    /// Every robot, by id.
    pub robots: Vec<RobotSeries>,
    /// The reference path of the leaders, if the scenario is known.
    pub reference: Vec<(f64, f64)>,
    /// Last logged time, in s.
    pub t_end: f64,
}

impl RunData {
    /// Reads `DIR/trajectory.csv` or `.parquet` (required), `DIR/adaptation.*`, `DIR/scenario.toml` and
    /// `DIR/membership.csv` (optional; the leaders of robots that joined or were reassigned).
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = lockstep::log::log_path(dir, "trajectory");
        let rows = read_trajectory(dir).map_err(|e| anyhow!("{e}"))?;
        if rows.is_empty() {
            return Err(anyhow!("{}: the log has no rows to plot", path.display()));
        }
        let nn = match read_adaptation(dir) {
            Ok(rows) => rows,
            Err(e) if e.missing => Vec::new(),
            Err(e) => return Err(anyhow!("{e}")),
        };
        let scenario = Scenario::load(&dir.join("scenario.toml").display().to_string()).ok();
        let members_path = dir.join("membership.csv");
        let members = match std::fs::read_to_string(&members_path) {
            Ok(t) => {
                parse_membership(&t).map_err(|e| anyhow!("{}: {e}", members_path.display()))?
            }
            Err(_) => Vec::new(),
        };
        let mut robots: BTreeMap<u32, RobotSeries> = BTreeMap::new();
        for r in rows {
            let e = robots.entry(r.robot).or_insert_with(|| {
                // A robot that joined at or before its first row takes that join's leader.
                let joined = members
                    .iter()
                    .filter(|m| m.robot == r.robot && m.tick <= r.tick)
                    .rfind(|m| m.event == MembershipEvent::Joined);
                let leader = match joined {
                    Some(m) => m.slot.map(|s| s.leader),
                    None => scenario
                        .as_ref()
                        .and_then(|s| s.robot(r.robot))
                        .and_then(|s| s.leader),
                };
                RobotSeries {
                    id: r.robot,
                    leader,
                    relinks: members
                        .iter()
                        .filter(|m| m.robot == r.robot && m.event == MembershipEvent::Relinked)
                        .filter_map(|m| Some((m.tick, m.slot?.leader)))
                        .collect(),
                    follower: false,
                    rows: Vec::new(),
                    nn: Vec::new(),
                }
            });
            e.follower |= r.formation.is_some();
            e.rows.push(r);
        }
        for n in nn {
            if let Some(r) = robots.get_mut(&n.robot) {
                r.nn.push(n);
            }
        }
        let t_end = robots
            .values()
            .filter_map(|r| r.rows.last())
            .map(|r| r.t)
            .fold(0.0, f64::max);
        let last_tick = robots
            .values()
            .filter_map(|r| r.rows.last())
            .map(|r| r.tick)
            .max()
            .unwrap_or(0);
        if last_tick > MAX_REFERENCE_TICKS && scenario.is_some() {
            eprintln!(
                "plot: {}: the log reaches tick {last_tick}; the reference path is drawn to tick {MAX_REFERENCE_TICKS} only",
                path.display()
            );
        }
        let reference = scenario
            .as_ref()
            .map(|s| reference_path(&s.reference, s.step, last_tick.min(MAX_REFERENCE_TICKS)))
            .unwrap_or_default();
        Ok(Self {
            name: scenario.map_or_else(
                || {
                    dir.file_name()
                        .map_or("run".into(), |n| n.to_string_lossy().into_owned())
                },
                |s| s.name,
            ),
            robots: robots.into_values().collect(),
            reference,
            t_end,
        })
    }
}

/// The most ticks the reference path is integrated for (2.8 h of the paper's 1 ms step, a
/// second or two of work): a log, a file from anywhere, may claim any tick.
const MAX_REFERENCE_TICKS: u64 = 10_000_000;

/// Most points kept of the reference path (it is decimated to fewer for drawing).
const REFERENCE_POINTS: u64 = 20_000;

/// The reference pose `(x_r, y_r)` from tick 0 to tick `ticks`, every 10 ticks (or more, to
/// keep at most [`REFERENCE_POINTS`]).
fn reference_path(spec: &ReferenceSpec, h: f64, ticks: u64) -> Vec<(f64, f64)> {
    let mut q: ReferencePose = spec.start();
    let every = (ticks / REFERENCE_POINTS).max(10);
    let mut out = Vec::with_capacity((ticks / every) as usize + 2);
    for k in 0..=ticks {
        if k % every == 0 || k == ticks {
            out.push((q.x, q.y));
        }
        q = spec.advance(q, k as f64 * h, (k + 1) as f64 * h, h);
    }
    out
}

/// At most `max` points of `(x, y)`, keeping each bucket's smallest and largest `y` so that
/// peaks survive.
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 4 {
        return points.to_vec();
    }
    let buckets = max / 2;
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for p in chunk {
            if p.1 < lo.1 {
                lo = *p;
            }
            if p.1 > hi.1 {
                hi = *p;
            }
        }
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_peaks() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 4321 { 9.0 } else { (i as f64).sin() }))
            .collect();
        let d = decimate(&pts, 500);
        assert!(d.len() <= 502);
        assert!(d.iter().any(|p| p.1 == 9.0));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
