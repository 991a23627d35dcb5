//! A finished run, read once from its directory for `orchestrator view DIR`: every logged tick
//! indexed, frames served every `stride` ticks for playback and any single tick exactly.

use std::path::Path;

use anyhow::anyhow;
use lockstep::log::{parse_membership, read_link, read_trajectory, TrajectoryRow};
use scenario::Scenario;

use super::scene::{robots, Meta, ReferenceTrack, Sensed, Slots, Snapshot};
use crate::setup::BadInput;

/// Most frames the page is sent for playback; `stride` is chosen to keep to it.
const MAX_FRAMES: u64 = 5000;

/// Most robots summed over the frames the page is sent for playback (a swarm's playback has
/// fewer frames: at most 500 of 1000 robots, 50 of 10,000), so that a swarm's replay opens in
/// a second or two; `/api/frame?tick=N` still shows any tick exactly.
const MAX_ROBOT_SAMPLES: u64 = 500_000;

/// Most points of the reference path sent.
const REFERENCE_POINTS: u64 = 4000;

/// A run's logs, ready to show.
pub struct Replay {
    /// What the page is told first.
    pub meta: Meta,
    rows: Vec<TrajectoryRow>,
    /// `(tick, first row, end row)` of every logged tick, in order.
    ticks: Vec<(u64, usize, usize)>,
    slots: Slots,
    reference: Option<Scenario>,
    /// Leader of each follower row, from `link.csv`, when the run kept it.
    links: Vec<(u64, u32, u32)>,
}

impl Replay {
    /// Reads `DIR/trajectory.csv` or `.parquet` (required; a missing or unreadable one is bad input, exit 2),
    /// and `DIR/scenario.toml`, `DIR/membership.csv` and `DIR/link.csv` if they are there.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = lockstep::log::log_path(dir, "trajectory");
        // Bad input in a file: the error names it.
        let bad = |p: &Path, m: String| anyhow::Error::from(BadInput::in_file(p, m));
        let rows = read_trajectory(dir).map_err(|e| {
            if e.missing {
                bad(
                    &path,
                    format!(
                        "cannot read the run's trajectory ({}): is {} the directory of a run (`--out` of simulate or spawn)?",
                        e.problem.trim_start_matches("cannot read it: "),
                        dir.display()
                    ),
                )
            } else {
                bad(&e.path, e.problem)
            }
        })?;
        if rows.is_empty() {
            return Err(bad(&path, "the log has no rows to show".into()));
        }
        let scenario_path = dir.join("scenario.toml");
        let scenario = if scenario_path.exists() {
            Some(
                Scenario::load(&scenario_path.display().to_string())
                    .map_err(|e| anyhow::Error::from(BadInput(e)))?,
            )
        } else {
            None
        };
        let optional = |name: &str| -> anyhow::Result<Option<String>> {
            let p = dir.join(name);
            match std::fs::read_to_string(&p) {
                Ok(t) => Ok(Some(t)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(anyhow!("cannot read {}: {e}", p.display())),
            }
        };
        let members = match optional("membership.csv")? {
            Some(t) => {
                parse_membership(&t).map_err(|e| bad(&dir.join("membership.csv"), e.to_string()))?
            }
            None => Vec::new(),
        };
        let links = match read_link(dir) {
            Ok(rows) => rows
                .into_iter()
                .map(|l| (l.tick, l.robot, l.leader))
                .collect(),
            Err(e) if e.missing => Vec::new(),
            Err(e) => return Err(bad(&e.path, e.problem)),
        };
        let mut ticks: Vec<(u64, usize, usize)> = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            match ticks.last_mut() {
                Some(last) if last.0 == r.tick => last.2 = i + 1,
                Some(last) if last.0 > r.tick => {
                    return Err(bad(
                        &path,
                        format!(
                            "tick {} after tick {}: the rows are not in tick order",
                            r.tick, last.0
                        ),
                    ))
                }
                _ => ticks.push((r.tick, i, i + 1)),
            }
        }
        let (first, last) = (ticks[0].0, ticks[ticks.len() - 1].0);
        let most = ticks.iter().map(|t| t.2 - t.1).max().unwrap_or(1) as u64;
        let stride = stride_for(&ticks, (MAX_ROBOT_SAMPLES / most).clamp(2, MAX_FRAMES));
        let reference = scenario
            .as_ref()
            .map(|s| reference_path(s, last))
            .unwrap_or_default();
        let meta = Meta {
            mode: "replay",
            name: scenario.as_ref().map_or_else(
                || {
                    dir.file_name()
                        .map_or("run".into(), |n| n.to_string_lossy().into_owned())
                },
                |s| s.name.clone(),
            ),
            step: scenario.as_ref().map_or_else(|| step_of(&rows), |s| s.step),
            front_offset: scenario
                .as_ref()
                .map_or(0.25, |s| s.plant.body.front_offset),
            first_tick: first,
            last_tick: last,
            stride,
            reference,
            sim: None,
            palette: crate::palette::palette_hex(),
        };
        Ok(Self {
            meta,
            slots: Slots::new(scenario.as_ref(), members),
            reference: scenario,
            rows,
            ticks,
            links,
        })
    }

    /// Number of logged ticks.
    pub fn len(&self) -> usize {
        self.ticks.len()
    }

    /// Whether no tick was logged (never: [`Replay::read`] refuses an empty log).
    pub fn is_empty(&self) -> bool {
        self.ticks.is_empty()
    }

    /// The frames for playback: every `stride`-th logged tick and the last one.
    pub fn frames(&self) -> Vec<Snapshot> {
        let mut track = self.reference.as_ref().map(ReferenceTrack::new);
        let stride = self.meta.stride;
        let n = self.ticks.len();
        self.ticks
            .iter()
            .enumerate()
            .filter(|(i, (tick, _, _))| {
                (tick - self.meta.first_tick).is_multiple_of(stride) || *i == n - 1
            })
            .map(|(i, _)| self.frame(i, track.as_mut()))
            .collect()
    }

    /// The frame of `tick` exactly, or of the last logged tick before it; `None` before the
    /// first.
    pub fn frame_at(&self, tick: u64) -> Option<Snapshot> {
        let i = match self.ticks.binary_search_by_key(&tick, |t| t.0) {
            Ok(i) => i,
            Err(0) => return None,
            Err(i) => i - 1,
        };
        let mut track = self.reference.as_ref().map(ReferenceTrack::new);
        Some(self.frame(i, track.as_mut()))
    }

    fn frame(&self, i: usize, track: Option<&mut ReferenceTrack>) -> Snapshot {
        let (tick, from, to) = self.ticks[i];
        let rows = &self.rows[from..to];
        let links = self.links_at(tick);
        let sorted = links.is_sorted_by_key(|l| l.1);
        let sensed: Vec<Sensed> = rows
            .iter()
            .map(|r| Sensed {
                id: r.robot,
                pose: [r.state.x, r.state.y, r.state.theta],
                leader: leader_in(links, sorted, r.robot),
                errors: r.formation.map(|f| (f.separation, f.bearing)),
                sensing: None,
            })
            .collect();
        Snapshot {
            tick,
            t: rows[0].t,
            reference: track.and_then(|t| t.at(tick)),
            robots: robots(tick, &sensed, &self.slots),
            tps: None,
            realtime: None,
            ended: false,
        }
    }

    /// The `link.csv` rows of `tick` (none when the run kept no `link.csv`).
    fn links_at(&self, tick: u64) -> &[(u64, u32, u32)] {
        let from = self.links.partition_point(|l| l.0 < tick);
        let to = from + self.links[from..].partition_point(|l| l.0 == tick);
        &self.links[from..to]
    }
}

/// `robot`'s leader in the `link.csv` rows of one tick: found by bisection when they are
/// `sorted` by robot (as the plant writes them), else by a search.
fn leader_in(links: &[(u64, u32, u32)], sorted: bool, robot: u32) -> Option<u32> {
    if sorted {
        let i = links.binary_search_by_key(&robot, |l| l.1).ok()?;
        Some(links[i].2)
    } else {
        links.iter().find(|l| l.1 == robot).map(|l| l.2)
    }
}

/// The smallest of 1, 2, 5, 10, 20, 50, ... ticks that keeps the logged `ticks` (`(tick, _,
/// _)`, in order) to `frames` frames: those a whole number of strides after the first, and
/// the last.
fn stride_for(ticks: &[(u64, usize, usize)], frames: u64) -> u64 {
    let first = ticks.first().map_or(0, |t| t.0);
    let on = |t: u64, s: u64| (t - first).is_multiple_of(s);
    let count = |s: u64| {
        let last = ticks.last().is_some_and(|t| !on(t.0, s));
        ticks.iter().filter(|t| on(t.0, s)).count() as u64 + u64::from(last)
    };
    let mut base = 1u64;
    loop {
        for m in [1, 2, 5] {
            let s = base.saturating_mul(m);
            if count(s) <= frames || s == u64::MAX {
                return s;
            }
        }
        base = base.saturating_mul(10);
    }
}

/// The step of a log without its scenario: `t / tick` of its last row.
fn step_of(rows: &[TrajectoryRow]) -> f64 {
    rows.iter()
        .rev()
        .find(|r| r.tick > 0)
        .map_or(0.001, |r| r.t / r.tick as f64)
}

/// The reference path from tick 0 to `last`, at most [`REFERENCE_POINTS`] points.
fn reference_path(s: &Scenario, last: u64) -> Vec<[f64; 2]> {
    let last = last.min(super::scene::MAX_REFERENCE_TICKS);
    let every = last.div_ceil(REFERENCE_POINTS).max(1);
    let mut track = ReferenceTrack::new(s);
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        if let Some(p) = track.at(k) {
            out.push([p[0], p[1]]);
        }
        if k >= last {
            break out;
        }
        k = (k + every).min(last);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn logged(ticks: impl Iterator<Item = u64>) -> Vec<(u64, usize, usize)> {
        ticks.map(|t| (t, 0, 1)).collect()
    }

    #[test]
    fn the_stride_keeps_the_frames_few() {
        let every = |n: u64| logged(0..n);
        assert_eq!(stride_for(&every(1), MAX_FRAMES), 1);
        assert_eq!(stride_for(&every(5000), MAX_FRAMES), 1);
        assert_eq!(stride_for(&every(20001), MAX_FRAMES), 5);
        assert_eq!(stride_for(&every(60001), MAX_FRAMES), 20);
        assert!(stride_for(&logged([0, u64::MAX].into_iter()), 1) > 1 << 60);
    }

    #[test]
    fn a_swarm_or_a_sparse_log_gets_the_frames_it_can_afford() {
        // 1000 robots for 5 s at 1 ms: 251 frames, every 20 ticks.
        let frames = MAX_ROBOT_SAMPLES / 1000;
        assert_eq!(stride_for(&logged(0..=5000), frames), 20);
        assert_eq!(stride_for(&logged(0..=4990), frames), 10);
        // Every 10th tick logged: the stride counts logged ticks, not the span; 10,000 robots
        // get 26 frames of 51.
        let sparse = logged((0..=500).step_by(10));
        assert_eq!(stride_for(&sparse, MAX_ROBOT_SAMPLES / 10_000), 20);
        assert_eq!(stride_for(&sparse, 100), 1);
    }
}
