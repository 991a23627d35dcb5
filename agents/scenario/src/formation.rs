//! Generated formations of any size: `wedge`, `column` and `tree` (`--formation`).
//!
//! A generated formation replaces a scenario's robots and keeps everything else (reference,
//! duration, gains, plant). Robot 0 is the apex leader at the scenario's first leader-less
//! robot's initial pose; every follower starts [`START_BEHIND`] behind its slot, with the apex
//! leader's heading, at rest. A robot whose id the base scenario also has keeps that robot's
//! friction (so the paper's robots 0-2 keep the model's table, docs/model.md §1); the others
//! are drawn from the seeded generator ([`crate::generated_friction`]).
//!
//! With [`FormationLaw::Trail`] (`--law trail`) every follower runs the trail law (issue 16)
//! and starts [`START_BEHIND`] behind its *trail* slot at `t = 0`: on the straight line behind
//! the reference's start pose, at its arc length behind the root and its lane offset (the slot
//! that law keeps), rather than behind the paper's slot relative to the apex robot.

use std::fmt;
use std::str::FromStr;

use agents::path::TrailOffset;
use plant::{slot_pose, Pose};

use crate::control::ControllerSpec;
use crate::model::{PoseSpec, RobotSpec, Scenario};

/// How far behind its slot (along the apex leader's heading) a generated follower starts, in m.
pub const START_BEHIND: f64 = 0.5;

/// The shapes `--formation` can generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// The paper's V widened: follower `k` sits on arm `+120 deg` (odd `k`) or `-120 deg` (even
    /// `k`) at position `p = ceil(k / 2)` along it, keeping separation `p L` and that bearing to
    /// robot 0: every follower's leader is robot 0.
    Wedge,
    /// A chain: robot `k` follows robot `k - 1` at separation `L`, bearing 180 deg.
    Column,
    /// A binary tree of chains: robot `k` follows robot `(k - 1) / 2` at separation `L`, bearing
    /// `+120 deg` (odd `k`) or `-120 deg` (even `k`); depth grows as `log2 N`.
    Tree,
}

impl FromStr for Shape {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "wedge" => Ok(Shape::Wedge),
            "column" => Ok(Shape::Column),
            "tree" => Ok(Shape::Tree),
            _ => Err(format!(
                "unknown formation `{s}` (known: wedge, column, tree)"
            )),
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Shape::Wedge => "wedge",
            Shape::Column => "column",
            Shape::Tree => "tree",
        })
    }
}

/// The follower law of a generated formation (`--law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FormationLaw {
    /// The paper's follower law (4)-(18) on every follower (the default).
    #[default]
    Paper,
    /// The trail law (issue 16) on every follower; the root keeps the paper's leader law.
    Trail,
}

impl FromStr for FormationLaw {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Self::Paper),
            "trail" => Ok(Self::Trail),
            _ => Err(format!("unknown formation law `{s}` (known: paper, trail)")),
        }
    }
}

impl fmt::Display for FormationLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Paper => "paper",
            Self::Trail => "trail",
        })
    }
}

impl Shape {
    /// Leader, separation (in units of `L`) and bearing (deg) of follower `k >= 1`.
    pub fn link(&self, k: u32) -> (u32, f64, f64) {
        let side = if k % 2 == 1 { 120.0 } else { -120.0 };
        match self {
            Shape::Wedge => (0, k.div_ceil(2) as f64, side),
            Shape::Column => (k - 1, 1.0, 180.0),
            Shape::Tree => ((k - 1) / 2, 1.0, side),
        }
    }
}

/// `base` with its robots replaced by an `n`-robot `shape` of spacing `spacing` (m).
///
/// `n >= 1`, `spacing > 0` (the caller validates the result like any scenario).
pub fn generate(base: &Scenario, shape: Shape, n: u32, spacing: f64) -> Scenario {
    generate_with_law(base, shape, n, spacing, FormationLaw::Paper)
}

/// [`generate`] with every follower on `law` (the paper's: exactly [`generate`]).
pub fn generate_with_law(
    base: &Scenario,
    shape: Shape,
    n: u32,
    spacing: f64,
    law: FormationLaw,
) -> Scenario {
    let apex = base.robots.iter().find(|r| r.leader.is_none()).map_or(
        PoseSpec {
            x: 0.0,
            y: 0.0,
            theta_deg: 0.0,
        },
        |r| r.pose,
    );
    let d = base.plant.body.front_offset;
    let mut poses: Vec<Pose> = vec![apex.to_pose()];
    let mut offsets = vec![TrailOffset::default()];
    let start = base.reference.start();
    let mut robots = vec![RobotSpec {
        id: 0,
        leader: None,
        separation: None,
        bearing_deg: None,
        pose: apex,
        friction: base.robot(0).and_then(|r| r.friction),
        controller: None,
        agent: None,
    }];
    for k in 1..n {
        let (leader, units, bearing_deg) = shape.link(k);
        let separation = units * spacing;
        // The slot is placed relative to the leader's slot, so a chain's slots line up.
        let leader_slot = slot_of(&poses, leader);
        let slot = slot_pose(&leader_slot, separation, bearing_deg.to_radians(), d, 0.0);
        poses.push(slot);
        let offset = offsets[leader as usize].then(separation, bearing_deg.to_radians(), d);
        offsets.push(offset);
        let (start, controller) = match law {
            FormationLaw::Paper => (
                slot_pose(
                    &leader_slot,
                    separation,
                    bearing_deg.to_radians(),
                    d,
                    START_BEHIND,
                ),
                None,
            ),
            FormationLaw::Trail => {
                // On the straight line behind the reference's start: back S + START_BEHIND, Y
                // to the left.
                let (sin, cos) = start.theta.sin_cos();
                let back = offset.behind + START_BEHIND;
                let pose = Pose {
                    x: start.x - back * cos - offset.lateral * sin,
                    y: start.y - back * sin + offset.lateral * cos,
                    theta: start.theta,
                };
                (pose, Some(ControllerSpec::named("trail")))
            }
        };
        robots.push(RobotSpec {
            id: k,
            leader: Some(leader),
            separation: Some(separation),
            bearing_deg: Some(bearing_deg),
            pose: PoseSpec {
                x: start.x,
                y: start.y,
                theta_deg: start.theta.to_degrees(),
            },
            friction: base.robot(k).and_then(|r| r.friction),
            controller,
            agent: None,
        });
    }
    let suffix = match law {
        FormationLaw::Paper => String::new(),
        FormationLaw::Trail => "-trail".into(),
    };
    Scenario {
        name: format!("{}-{shape}-{n}{suffix}", base.name),
        robots,
        // The base's groups name the base's robots, which the formation replaces.
        groups: Vec::new(),
        ..base.clone()
    }
}

/// The slot pose of robot `id` (robot 0: its own pose).
fn slot_of(poses: &[Pose], id: u32) -> Pose {
    poses[id as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_follow_the_documented_shapes() {
        assert_eq!(Shape::Wedge.link(1), (0, 1.0, 120.0));
        assert_eq!(Shape::Wedge.link(2), (0, 1.0, -120.0));
        assert_eq!(Shape::Wedge.link(5), (0, 3.0, 120.0));
        assert_eq!(Shape::Column.link(7), (6, 1.0, 180.0));
        assert_eq!(Shape::Tree.link(5), (2, 1.0, 120.0));
        assert_eq!(Shape::Tree.link(6), (2, 1.0, -120.0));
    }

    #[test]
    fn a_generated_formation_is_a_valid_scenario() {
        let base = Scenario::load("wedge-s-curve").unwrap();
        for shape in [Shape::Wedge, Shape::Column, Shape::Tree] {
            let s = generate(&base, shape, 16, 2.0).resolved();
            s.validate().unwrap();
            assert_eq!(s.robots.len(), 16);
            assert_eq!(
                s.robots[1].friction, base.robots[1].friction,
                "paper robots keep the model's friction table"
            );
        }
        let one = generate(&base, Shape::Column, 1, 2.0).resolved();
        one.validate().unwrap();
    }

    #[test]
    fn a_follower_starts_behind_its_slot() {
        let base = Scenario::load("wedge-s-curve").unwrap();
        let s = generate(&base, Shape::Column, 2, 2.0).resolved();
        let mut p = s.plant_config().plant();
        // Put robot 1 on its slot: the formation error is then zero.
        let leader = s.robots[0].pose.to_pose();
        let slot = slot_pose(&leader, 2.0, std::f64::consts::PI, 0.25, 0.0);
        let f = s.robots[1].friction.unwrap();
        p.add_robot(1, slot, f, s.robots[1].slot());
        let m = p.measure(1).unwrap();
        let e = p.formation_error(1, &m).unwrap();
        assert!(
            e.separation.abs() < 1e-12 && e.bearing.abs() < 1e-12,
            "{e:?}"
        );
        // And the generated start is START_BEHIND further back.
        let start = s.robots[1].pose.to_pose();
        let gap = ((start.x - slot.x).powi(2) + (start.y - slot.y).powi(2)).sqrt();
        assert!((gap - START_BEHIND).abs() < 1e-9);
    }

    #[test]
    fn a_trail_follower_starts_behind_its_trail_slot() {
        let base = Scenario::load("wedge-s-curve").unwrap();
        let s = generate_with_law(&base, Shape::Tree, 4, 2.0, FormationLaw::Trail).resolved();
        s.validate().unwrap();
        assert_eq!(s.name, "wedge-s-curve-tree-4-trail");
        assert_eq!(s.robots[0].controller, Some(ControllerSpec::named("paper")));
        // Robot 3: behind 1 behind 0 at +120 deg: S = 2.5 m, Y = 2 sqrt(3) m, from the
        // reference's start (the origin, heading 0), then START_BEHIND further back.
        let r = &s.robots[3];
        assert_eq!(r.controller, Some(ControllerSpec::named("trail")));
        assert!(
            (r.pose.x + 2.5 + START_BEHIND).abs() < 1e-12,
            "{:?}",
            r.pose
        );
        assert!((r.pose.y - 2.0 * 3f64.sqrt()).abs() < 1e-12, "{:?}", r.pose);
        assert_eq!(r.pose.theta_deg, 0.0);
        // The paper's law is the default and generates what it always did.
        let paper = generate_with_law(&base, Shape::Tree, 4, 2.0, FormationLaw::Paper);
        assert_eq!(
            paper.to_toml(),
            generate(&base, Shape::Tree, 4, 2.0).to_toml()
        );
        assert_eq!("trail".parse::<FormationLaw>(), Ok(FormationLaw::Trail));
        assert!("trial"
            .parse::<FormationLaw>()
            .unwrap_err()
            .contains("known: paper, trail"));
    }
}
