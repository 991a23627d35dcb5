//! The sensor model of docs/model.md §1 (Assumptions 1 and 6): separation and bearing.

use crate::angle::wrap;
use crate::body::Body;

/// What a robot measures of itself, exactly: axle-midpoint pose and body velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnMeasurement {
    /// `x`, in m.
    pub x: f64,
    /// `y`, in m.
    pub y: f64,
    /// Heading `theta`, unwrapped, in rad.
    pub theta: f64,
    /// Linear velocity `v`, in m/s.
    pub v: f64,
    /// Angular velocity `w`, in rad/s.
    pub w: f64,
}

impl OwnMeasurement {
    /// The exact measurement of a body.
    pub fn of(body: &Body) -> Self {
        let s = body.state;
        Self {
            x: s.x,
            y: s.y,
            theta: s.theta,
            v: s.v,
            w: s.w,
        }
    }
}

/// What a follower `j` senses of its leader `i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeaderSensing {
    /// Separation `l_ij = |p_j - c_i|` (leader axle midpoint to follower front point), in m.
    pub separation: f64,
    /// Bearing `psi_ij = wrap(atan2(p_j - c_i) - theta_i)` of the follower in the leader's frame,
    /// in rad, in `(-pi, pi]`.
    pub bearing: f64,
}

impl LeaderSensing {
    /// Separation and bearing of `follower` to `leader`; `d` is the front-point offset.
    ///
    /// With this definition `p_j = c_i + l_ij e(theta_i + psi_ij)`, and the derivatives (6) and
    /// (7) of the paper hold exactly.
    pub fn between(follower: &Body, leader: &Body, d: f64) -> Self {
        let p = follower.front_point(d);
        let rel_x = p[0] - leader.state.x;
        let rel_y = p[1] - leader.state.y;
        Self {
            separation: rel_x.hypot(rel_y),
            bearing: wrap(rel_y.atan2(rel_x) - leader.state.theta),
        }
    }
}

/// A follower's formation error, as logged (docs/model.md §8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormationError {
    /// `sep_err = l_d - l_ij`, in m.
    pub separation: f64,
    /// `bearing_err = wrap(psi_d - psi_ij)`, in rad.
    pub bearing: f64,
}

impl FormationError {
    /// The error of `sensed` against the desired separation `l_d` (m) and bearing `psi_d` (rad).
    pub fn new(sensed: &LeaderSensing, separation_d: f64, bearing_d: f64) -> Self {
        Self {
            separation: separation_d - sensed.separation,
            bearing: wrap(bearing_d - sensed.bearing),
        }
    }
}

/// The pose of a follower on its slot: its front point at separation `l_d` and bearing `psi_d`
/// from `leader` (`p_j = c_i + l_d e(theta_i + psi_d)`, docs/model.md §1), heading `theta_i`, then
/// moved `behind` m back along that heading.
pub fn slot_pose(
    leader: &crate::Pose,
    separation_d: f64,
    bearing_d: f64,
    d: f64,
    behind: f64,
) -> crate::Pose {
    let front = crate::angle::unit(leader.theta + bearing_d) * separation_d;
    let back = crate::angle::unit(leader.theta) * (d + behind);
    crate::Pose {
        x: leader.x + front[0] - back[0],
        y: leader.y + front[1] - back[1],
        theta: leader.theta,
    }
}
