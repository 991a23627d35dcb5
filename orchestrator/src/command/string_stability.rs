//! `orchestrator string-stability`: measures how a disturbance grows from link to link in
//! generated formations, with the paper's follower law and with the trail law (issue 16) side
//! by side, and writes the Markdown page `docs/string-stability.md`.
//!
//! The runs are single-process reference runs (the co-simulation is bit-identical to them).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use lockstep::log::TrajectoryRow;
use scenario::formation::{generate_with_law, FormationLaw, Shape};
use scenario::Scenario;

use crate::reference_run::ReferenceRun;
use crate::setup::DEFAULT_SPACING;

/// Flags of `string-stability`.
#[derive(Clone, Debug, clap::Args)]
pub struct StringStabilityArgs {
    /// Where to write the page.
    #[arg(long, value_name = "FILE", default_value = "docs/string-stability.md")]
    pub out: PathBuf,
    /// Robots per formation, 2 to 10000 (a scenario's limit).
    #[arg(long, value_name = "N", default_value_t = 16,
          value_parser = clap::value_parser!(u32).range(2..=scenario::MAX_ROBOT_ID as i64 + 1))]
    pub robots: u32,
    /// Spacings L to compare, in m.
    #[arg(long, value_name = "L,L", value_delimiter = ',', default_values_t = [DEFAULT_SPACING, 1.0])]
    pub spacings: Vec<f64>,
    /// Base scenario (its reference, duration, gains and plant are kept).
    #[arg(long, value_name = "NAME|FILE", default_value = "wedge-s-curve")]
    pub scenario: String,
    /// Follower laws to compare: paper, trail.
    #[arg(long, value_name = "LAW,LAW", value_delimiter = ',', default_values_t = [FormationLaw::Paper, FormationLaw::Trail])]
    pub laws: Vec<FormationLaw>,
}

/// Time of the turn-rate reversal of the s-curve, in s: the second disturbance.
const REVERSAL: f64 = 10.0;
/// End of the start transient for the "after start" window, in s.
const AFTER_START: f64 = 3.0;
/// Formation error below which a follower counts as settled, in m.
const SETTLED: f64 = 0.01;

/// One follower's figures in one run.
struct FollowerFigures {
    robot: u32,
    leader: u32,
    depth: u32,
    /// Peak |sep_err| in [AFTER_START, REVERSAL].
    peak_start: f64,
    /// Peak |sep_err| after the reversal.
    peak_reversal: f64,
    /// Last time before the reversal with |sep_err| >= SETTLED (settling time), in s.
    settled_at: f64,
    /// Peak slot error `hypot(e1, e2)` for t >= AFTER_START (the trail law's own errors), in m.
    peak_slot: f64,
    /// Peak |sep_err| for t >= AFTER_START, in m.
    peak_sep: f64,
    /// Peak |bearing_err| for t >= AFTER_START, in rad.
    peak_bearing: f64,
    /// The heading response after the reversal: peak |w| over the reference's peak |w_r|, in
    /// rad/s.
    turn_excess: f64,
}

fn links(scenario: &Scenario, rows: &[TrajectoryRow]) -> Vec<FollowerFigures> {
    let mut out: Vec<FollowerFigures> = scenario
        .robots
        .iter()
        .filter_map(|r| {
            let leader = r.leader?;
            let mut depth = 1;
            let mut at = leader;
            while let Some(up) = scenario.robot(at).and_then(|x| x.leader) {
                depth += 1;
                at = up;
            }
            Some(FollowerFigures {
                robot: r.id,
                leader,
                depth,
                peak_start: 0.0,
                peak_reversal: 0.0,
                settled_at: 0.0,
                peak_slot: 0.0,
                peak_sep: 0.0,
                peak_bearing: 0.0,
                turn_excess: 0.0,
            })
        })
        .collect();
    let w_r = rows
        .iter()
        .map(|r| scenario.reference.velocity(r.t).1.abs())
        .fold(0.0, f64::max);
    for row in rows {
        let Some(f) = row.formation else { continue };
        let Some(l) = out.iter_mut().find(|l| l.robot == row.robot) else {
            continue;
        };
        let e = f.separation.abs();
        if !e.is_finite() {
            l.peak_start = f64::INFINITY;
            continue;
        }
        if row.t >= AFTER_START {
            if let Some(err) = row.e {
                l.peak_slot = l.peak_slot.max(err[0].hypot(err[1]));
            }
            l.peak_sep = l.peak_sep.max(e);
            l.peak_bearing = l.peak_bearing.max(f.bearing.abs());
        }
        if row.t > REVERSAL {
            l.turn_excess = l.turn_excess.max(row.state.w.abs() - w_r);
        }
        if row.t >= AFTER_START && row.t <= REVERSAL {
            l.peak_start = l.peak_start.max(e);
        }
        if row.t > REVERSAL {
            l.peak_reversal = l.peak_reversal.max(e);
        }
        if row.t <= REVERSAL && e >= SETTLED {
            l.settled_at = row.t;
        }
    }
    out
}

fn ratio(num: f64, den: f64) -> String {
    if den > 0.0 && num.is_finite() {
        format!("{:.1}", num / den)
    } else {
        "-".into()
    }
}

fn metres(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "diverged".into()
    }
}

/// Runs every shape at every spacing and writes the page.
pub fn run(args: &StringStabilityArgs) -> anyhow::Result<PathBuf> {
    let base = Scenario::load(&args.scenario)?;
    let d = base.plant.body.front_offset;
    let mut page = String::new();
    let _ = writeln!(
        page,
        "# String stability of the paper's follower law, and the trail law beside it\n\n\
         Generated by `orchestrator string-stability --robots {n} --spacings {sp}` \
         (single-process reference runs of scenario `{sc}`, {dur} s; the co-simulation gives the \
         same numbers bit for bit). Do not edit by hand.\n\n\
         Each follower keys its law to its own leader's measured motion and front-point geometry \
         (docs/model.md §4). In a chain a disturbance therefore passes from link to link, and the \
         follower's separation error answers its leader's heading wobble through the lever arm \
         `l_d / d` (here `d = {d}` m; 8 with the paper's spacing `l_d = 2` m). An independent \
         implementation of SPEC measured the error growing by roughly that factor per link in a \
         16-robot column, until robots far down the column lose formation. That is the law's \
         behaviour, not a defect of the simulator, and the law is left as the paper gives it; the \
         tables below are this implementation's own measurements, with a measured reading under \
         each.\n\n\
         Two disturbances hit every formation: the start (robots start {behind} m behind their \
         slots, at rest) and the turn-rate reversal of the reference at t = {rev} s. \
         *Peak after start* is the largest `|sep_err|` over {a} s <= t <= {rev} s, *peak after \
         reversal* over t > {rev} s, *gain* the ratio of a follower's peak to its leader's \
         (followers of the apex leader have none). *Settled at* is the last time before {rev} s \
         with `|sep_err| >= {settled}` m.\n\n\
         {trail}\n",
        n = args.robots,
        sp = args
            .spacings
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(","),
        sc = args.scenario,
        dur = base.duration,
        behind = scenario::formation::START_BEHIND,
        rev = REVERSAL,
        a = AFTER_START,
        settled = SETTLED,
        trail = TRAIL_INTRO,
    );
    if args.laws.contains(&FormationLaw::Paper) && args.laws.contains(&FormationLaw::Trail) {
        let _ = writeln!(page, "{FIGURES}\n");
    }
    for shape in [Shape::Column, Shape::Tree, Shape::Wedge] {
        let _ = writeln!(page, "## {shape}\n\n{}\n", describe(shape));
        for &spacing in &args.spacings {
            let mut by_law = vec![];
            for &law in &args.laws {
                let s = generate_with_law(&base, shape, args.robots, spacing, law).resolved();
                s.validate()
                    .map_err(|e| anyhow::anyhow!("generated {shape} of {}: {e}", args.robots))?;
                let mut run = ReferenceRun::new(&s);
                let mut rows = Vec::new();
                while run.step(&mut rows)? {}
                let ls = links(&s, &rows);
                match law {
                    FormationLaw::Paper => paper_table(&mut page, shape, spacing, d, &s, &ls),
                    FormationLaw::Trail => trail_table(&mut page, shape, spacing, &s, &ls),
                }
                by_law.push((law, ls));
            }
            if by_law.len() > 1 {
                heading_table(&mut page, shape, spacing, &by_law);
            }
        }
    }
    if let Some(dir) = args.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(&args.out, page)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    Ok(args.out.clone())
}

/// The paper's law's table of one shape and spacing.
fn paper_table(
    page: &mut String,
    shape: Shape,
    spacing: f64,
    d: f64,
    s: &Scenario,
    ls: &[FollowerFigures],
) {
    let _ = writeln!(
        page,
        "### {shape}, L = {spacing} m (l_d / d = {:.0} per unit of separation)\n",
        spacing / d
    );
    let _ = writeln!(
        page,
        "| robot | leader | link depth | separation l_d (m) | peak after start (m) | gain | peak after reversal (m) | gain | settled at (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for l in ls {
        let parent = ls.iter().find(|p| p.robot == l.leader);
        let sep = s.robot(l.robot).and_then(|r| r.separation).unwrap_or(0.0);
        let _ = writeln!(
            page,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.robot,
            l.leader,
            l.depth,
            sep,
            metres(l.peak_start),
            parent.map_or("-".into(), |p| ratio(l.peak_start, p.peak_start)),
            metres(l.peak_reversal),
            parent.map_or("-".into(), |p| ratio(l.peak_reversal, p.peak_reversal)),
            if l.peak_start.is_finite() {
                format!("{:.2}", l.settled_at)
            } else {
                "-".into()
            },
        );
    }
    let _ = writeln!(page, "\n{}\n", reading(shape, s, ls));
}

/// Slot errors under this hold the slot, in m (issue 16's done-when).
const SLOT_HELD: f64 = 0.05;

/// The trail law's table of one shape and spacing.
fn trail_table(
    page: &mut String,
    shape: Shape,
    spacing: f64,
    s: &Scenario,
    ls: &[FollowerFigures],
) {
    let _ = writeln!(page, "### {shape}, L = {spacing} m, trail law\n");
    let _ = writeln!(
        page,
        "| robot | leader | link depth | behind S (m) | lane Y (m) | peak slot error t >= {AFTER_START} s (m) | gain | peak \\|sep_err\\| t >= {AFTER_START} s (m) | peak \\|bearing_err\\| t >= {AFTER_START} s (deg) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for l in ls {
        let parent = ls.iter().find(|p| p.robot == l.leader);
        let offset = s
            .robot(l.robot)
            .and_then(|r| scenario::laws::trail_offset(s, r).ok())
            .unwrap_or_default();
        let _ = writeln!(
            page,
            "| {} | {} | {} | {:.2} | {:.2} | {} | {} | {} | {:.2} |",
            l.robot,
            l.leader,
            l.depth,
            offset.behind,
            offset.lateral,
            metres(l.peak_slot),
            parent.map_or("-".into(), |p| ratio(l.peak_slot, p.peak_slot)),
            metres(l.peak_sep),
            l.peak_bearing.to_degrees(),
        );
    }
    let worst = ls.iter().map(|l| l.peak_slot).fold(0.0, f64::max);
    let growth = ls
        .iter()
        .filter_map(|l| {
            let p = ls.iter().find(|p| p.robot == l.leader)?;
            (p.peak_slot > 0.0).then(|| l.peak_slot / p.peak_slot)
        })
        .reduce(f64::max)
        .map_or("none: every leader is the root".to_string(), |g| {
            format!("{g:.2}")
        });
    let sep = ls.iter().map(|l| l.peak_sep).fold(0.0, f64::max);
    // The tightest turn of the reference: a lane at |Y| >= this has its centre inside it.
    let radius = (0..=s.last_tick().unwrap_or(0))
        .map(|k| s.reference.velocity(k as f64 * s.step))
        .filter(|(_, w)| *w != 0.0)
        .map(|(v, w)| (v / w).abs())
        .fold(f64::INFINITY, f64::min);
    let lane = |l: &FollowerFigures| {
        s.robot(l.robot)
            .and_then(|r| scenario::laws::trail_offset(s, r).ok())
            .map_or(0.0, |o| o.lateral.abs())
    };
    // NaN (a diverged run) counts as lost.
    let lost: Vec<&FollowerFigures> = ls
        .iter()
        .filter(|l| l.peak_slot >= SLOT_HELD || l.peak_slot.is_nan())
        .collect();
    let names = |ls: &[&FollowerFigures]| {
        ls.iter()
            .map(|l| l.robot.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let verdict = if lost.is_empty() {
        format!("Every follower holds its slot within {SLOT_HELD} m.")
    } else if lost.iter().all(|l| lane(l) >= radius) {
        format!(
            "Robots {} exceed {SLOT_HELD} m: each one's lane lies {radius} m or more beside the path, beyond the centre of its tightest turn, where the lane has a cusp no robot can follow; every robot on a lane inside it holds its slot.",
            names(&lost)
        )
    } else {
        format!("Robots {} exceed {SLOT_HELD} m.", names(&lost))
    };
    let _ = writeln!(
        page,
        "\nMeasured: peak slot error {} (largest gain to a leader: {growth}), peak `|sep_err|` {} for t >= {AFTER_START} s. {verdict}\n",
        metres(worst),
        metres(sep),
    );
}

/// The heading response of both laws side by side: how far each robot's turn rate overshoots
/// the reference's after the reversal, and that overshoot's gain to its leader's.
fn heading_table(
    page: &mut String,
    shape: Shape,
    spacing: f64,
    by_law: &[(FormationLaw, Vec<FollowerFigures>)],
) {
    let _ = writeln!(
        page,
        "### {shape}, L = {spacing} m: heading response, both laws\n\n\
         Peak `|w| - max |w_r|` after the reversal (rad/s): how far a robot's turn rate overshoots \
         the path's, and its gain to its leader's.\n"
    );
    let mut head = String::from("| robot | leader | link depth |");
    let mut rule = String::from("|---|---|---|");
    for (law, _) in by_law {
        let _ = write!(head, " {law}: overshoot (rad/s) | {law}: gain |");
        rule.push_str("---|---|");
    }
    let _ = writeln!(page, "{head}\n{rule}");
    for (i, l) in by_law[0].1.iter().enumerate() {
        let _ = write!(page, "| {} | {} | {} |", l.robot, l.leader, l.depth);
        for (_, ls) in by_law {
            let me = &ls[i];
            let parent = ls.iter().find(|p| p.robot == me.leader);
            let _ = write!(
                page,
                " {:.2e} | {} |",
                me.turn_excess,
                parent.map_or("-".into(), |p| ratio(me.turn_excess, p.turn_excess))
            );
        }
        page.push('\n');
    }
    page.push('\n');
}

/// What the page says of the trail law.
const TRAIL_INTRO: &str = "The **trail law** (issue 16, docs/scenario.md \"Long chains: the trail law\") is \
    measured beside the paper's with the same generated formations, gains, plant and start (0.5 m \
    behind the slot, at rest; its slot at t = 0 lies on the straight line behind the reference's \
    start). A trail follower tracks its slot on the root's reference path (S m of arc behind the \
    root, on a lane Y m to its left) with the paper's leader law and adaptation, and never looks at \
    its leader's motion: an error does not pass from link to link, so the gains stay near 1 however \
    long the chain. Its tables give the slot error (the axle's distance to the slot, `hypot(e1, \
    e2)` of the log) and the paper's formation errors, which it does not steer on: it keeps lanes \
    along the path, so in a turn its bearing differs from the paper's fixed bearing by design (a \
    few degrees on the column; much more on the lanes of a tree, whose geometry bends with the \
    path).";

/// The trajectory figures of the 16-robot column, one per law.
const FIGURES: &str = "The 16-robot column at L = 2 m on the s-curve, paper's law (left) and trail \
    law (right), drawn by `orchestrator plot` from `orchestrator simulate --robots 16 --formation \
    column [--law trail]`:\n\n\
    <img src=\"string-stability/column-16-paper-trajectory.png\" width=\"49%\" alt=\"16-robot column, paper's law\"> \
    <img src=\"string-stability/column-16-trail-trajectory.png\" width=\"49%\" alt=\"16-robot column, trail law\">";

/// Peaks at or above this count as "lost formation", in m.
const LOST: f64 = 1.0;
/// Links whose leader's peak is below this are taken as unsaturated for the gain, in m.
const UNSATURATED: f64 = 0.1;

/// The measured reading of one table.
fn reading(shape: Shape, s: &Scenario, ls: &[FollowerFigures]) -> String {
    match shape {
        Shape::Column | Shape::Tree => {
            let gain = |pick: fn(&FollowerFigures) -> f64| {
                let gains: Vec<f64> = ls
                    .iter()
                    .filter_map(|l| {
                        let p = ls.iter().find(|p| p.robot == l.leader)?;
                        let (a, b) = (pick(l), pick(p));
                        (b > 0.0 && b < UNSATURATED && a.is_finite()).then(|| a / b)
                    })
                    .collect();
                if gains.is_empty() {
                    return "-".to_string();
                }
                let g = (gains.iter().map(|g| g.ln()).sum::<f64>() / gains.len() as f64).exp();
                format!("{g:.1} (over {} links)", gains.len())
            };
            let lost = ls
                .iter()
                .filter(|l| l.peak_start.max(l.peak_reversal) >= LOST)
                .map(|l| l.depth)
                .min();
            format!(
                "Measured: geometric-mean gain per link while the leader's peak is under {UNSATURATED} m: \
                 {} after the start, {} after the reversal. {}",
                gain(|l| l.peak_start),
                gain(|l| l.peak_reversal),
                match lost {
                    Some(d) => format!("From link depth {d} on, robots exceed {LOST} m of separation error: they have lost formation."),
                    None => format!("No robot exceeds {LOST} m of separation error."),
                }
            )
        }
        Shape::Wedge => {
            let mut by_p: std::collections::BTreeMap<u32, Vec<&FollowerFigures>> =
                Default::default();
            for l in ls {
                by_p.entry(l.robot.div_ceil(2)).or_default().push(l);
            }
            let mut out = String::from(
                "Measured by arm position p (both arms): settling time (the later arm) and peak after the reversal (the larger arm):\n\n| p | separation (m) | settled at (s) | peak after reversal (m) |\n|---|---|---|---|\n",
            );
            for (p, ls) in by_p {
                let never = ls.iter().any(|l| l.peak_start >= SETTLED);
                let settled = ls.iter().map(|l| l.settled_at).fold(0.0, f64::max);
                let peak = ls.iter().map(|l| l.peak_reversal).fold(0.0, f64::max);
                let sep = s
                    .robot(ls[0].robot)
                    .and_then(|r| r.separation)
                    .unwrap_or(0.0);
                let _ = writeln!(
                    out,
                    "| {p} | {sep} | {} | {} |",
                    if never {
                        "not before 10 s".to_string()
                    } else {
                        format!("{settled:.2}")
                    },
                    metres(peak)
                );
            }
            out.push_str("\nA slot p L away swings p L times the apex's heading error, so the error after the reversal grows with p, and so, less regularly, does the settling time.");
            out
        }
    }
}

fn describe(shape: Shape) -> &'static str {
    match shape {
        Shape::Column => "Robot k follows robot k - 1 at separation L, bearing 180 deg: a chain of N - 1 links.",
        Shape::Tree => "Robot k follows robot (k - 1) / 2 at separation L, bearing +120 deg (odd k) or -120 deg (even k): depth log2 N.",
        Shape::Wedge => "Follower k sits on arm +120 deg (odd k) or -120 deg (even k), position p = ceil(k / 2), separation p L to robot 0: one link each.",
    }
}
