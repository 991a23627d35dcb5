//! The start check: a robot's pose and slot against the plant's sanity bounds, for a scenario's
//! robots and for a follower that joins a running simulation.

use plant::Slot;

use crate::error::{shown, StartError};
use crate::model::PoseSpec;

/// Checks the numbers a robot starts with, its pose and (for a follower) its
/// `(separation, bearing_deg)`, against the plant's sanity bounds `sanity`
/// ([`plant::SanityLimits::check_start`]): the one check of a scenario's robots and of a
/// follower that joins a running simulation (`add-follower`, whose pose may be left to the
/// plant), so that neither can start what the plant would stop at once or run silently wrong.
/// Whether the leader exists is the caller's to check.
pub fn check_start(
    sanity: &plant::SanityLimits,
    pose: Option<&PoseSpec>,
    slot: Option<(f64, f64)>,
) -> Result<(), StartError> {
    use plant::{BadStart, StartField};
    let spec = (pose.copied(), slot);
    let pose = pose.map(PoseSpec::to_pose);
    let slot = slot.map(|(separation, bearing_deg)| Slot {
        leader: 0,
        separation,
        bearing: bearing_deg.to_radians(),
    });
    let key = |f: StartField| match f {
        StartField::X => "pose.x",
        StartField::Y => "pose.y",
        StartField::Theta => "pose.theta_deg",
        StartField::Separation => "separation",
        StartField::Bearing => "bearing_deg",
    };
    // Angles in the degrees they were given in.
    let given = |f: StartField, v: f64| match (f, spec) {
        (StartField::Theta, (Some(p), _)) => p.theta_deg,
        (StartField::Bearing, (_, Some((_, bearing_deg)))) => bearing_deg,
        _ => v,
    };
    let max_deg = plant::sanity::MAX_START_ANGLE.to_degrees().round();
    sanity
        .check_start(pose.as_ref(), slot.as_ref())
        .map_err(|bad| match bad {
            BadStart::NotFinite { field, value } => StartError {
                field: key(field),
                problem: format!(
                    "must be a finite number (got {})",
                    shown(given(field, value))
                ),
            },
            BadStart::TooFar { x, y, bound } => StartError {
                field: "pose",
                problem: format!(
                    "({}, {}) is {:e} m from the origin, beyond the sanity bound of {bound:e} m (plant.sanity.max_distance)",
                    shown(x),
                    shown(y),
                    x.hypot(y)
                ),
            },
            BadStart::Separation { value, bound } => StartError {
                field: "separation",
                problem: format!(
                    "must be in (0, {bound:e}] m, the sanity bound plant.sanity.max_distance (got {})",
                    shown(value)
                ),
            },
            BadStart::Angle { field, value } => StartError {
                field: key(field),
                problem: format!(
                    "must be within ±{max_deg} deg, 100 turns (got {})",
                    shown(given(field, value))
                ),
            },
        })
}
