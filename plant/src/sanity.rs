//! Numerical faults: a state or a command that is not finite, or so large that no robot of this
//! model could reach it (huge gains, an unstable law under development). The run stops with a
//! [`NumericalFault`] naming the robot, the tick and the quantity, instead of logging NaNs for
//! the rest of the run. The paper is silent here; the bounds are this project's (docs/model.md,
//! Numerical sanity bounds).

use serde::{Deserialize, Serialize};

use crate::state::BodyState;
use crate::{Pose, Slot};

/// The largest angle a robot may start with, in rad: an initial heading or a desired bearing
/// within ±100 turns (±36000 deg). `theta` is integrated unwrapped, and far beyond this the step
/// `h w` is lost in its rounding (at 1e13 rad a 1 ms step of 1 rad/s no longer moves it): the
/// run would go on, silently wrong.
pub const MAX_START_ANGLE: f64 = 200.0 * std::f64::consts::PI;

/// A number a robot starts with: its pose, or its slot behind its leader.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartField {
    /// Pose `x`.
    X,
    /// Pose `y`.
    Y,
    /// Initial heading `theta`.
    Theta,
    /// Desired separation `l_d`.
    Separation,
    /// Desired bearing `psi_d`.
    Bearing,
}

/// Why a robot cannot start with its pose or slot: the plant would stop the run on it at once,
/// or run on silently wrong. Found by [`SanityLimits::check_start`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BadStart {
    /// A number that is NaN or infinite.
    NotFinite {
        /// Which.
        field: StartField,
        /// Its value.
        value: f64,
    },
    /// The pose is farther from the origin than `max_distance`.
    TooFar {
        /// Pose `x`, in m.
        x: f64,
        /// Pose `y`, in m.
        y: f64,
        /// `plant.sanity.max_distance`, in m.
        bound: f64,
    },
    /// The separation is not in `(0, max_distance]`.
    Separation {
        /// Its value, in m.
        value: f64,
        /// `plant.sanity.max_distance`, in m.
        bound: f64,
    },
    /// A heading or bearing beyond ±[`MAX_START_ANGLE`].
    Angle {
        /// Which.
        field: StartField,
        /// Its value, in rad.
        value: f64,
    },
}

/// Bounds past which a run is stopped as numerically broken. They mark where the numbers, not
/// the robots, have broken down: the paper's wedge stays below 2e3 V and 6 m/s, and even a
/// string-unstable 64-robot column (robots far down it lose formation) peaks near 1e5 V,
/// 2e3 m/s and 2e3 rad/s and still integrates meaningfully; the defaults are three orders of
/// magnitude beyond that. Set them in `[plant.sanity]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SanityLimits {
    /// Largest motor voltage `|u_r|`, `|u_l|`, in V. Default 1e8.
    pub max_voltage: f64,
    /// Largest linear speed `|v|`, in m/s. Default 1e6.
    pub max_speed: f64,
    /// Largest turn rate `|w|`, in rad/s. Default 1e6.
    pub max_turn_rate: f64,
    /// Largest distance of the axle midpoint from the origin, in m. Default 1e9.
    pub max_distance: f64,
}

impl Default for SanityLimits {
    fn default() -> Self {
        Self {
            max_voltage: 1e8,
            max_speed: 1e6,
            max_turn_rate: 1e6,
            max_distance: 1e9,
        }
    }
}

/// A checked quantity of a robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Axle midpoint `x`.
    X,
    /// Axle midpoint `y`.
    Y,
    /// Heading `theta`.
    Theta,
    /// Linear velocity `v`.
    V,
    /// Angular velocity `omega`.
    Omega,
    /// Distance of the axle midpoint from the origin.
    Distance,
    /// Right motor voltage `u_r`.
    Ur,
    /// Left motor voltage `u_l`.
    Ul,
}

impl Quantity {
    const ALL: [Quantity; 8] = [
        Quantity::X,
        Quantity::Y,
        Quantity::Theta,
        Quantity::V,
        Quantity::Omega,
        Quantity::Distance,
        Quantity::Ur,
        Quantity::Ul,
    ];

    /// Its name, as the log's header names it.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::X => "x",
            Quantity::Y => "y",
            Quantity::Theta => "theta",
            Quantity::V => "v",
            Quantity::Omega => "omega",
            Quantity::Distance => "distance from the origin",
            Quantity::Ur => "u_r",
            Quantity::Ul => "u_l",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::X | Quantity::Y | Quantity::Distance => "m",
            Quantity::Theta => "rad",
            Quantity::V => "m/s",
            Quantity::Omega => "rad/s",
            Quantity::Ur | Quantity::Ul => "V",
        }
    }

    /// The key of `[plant.sanity]` that bounds it, if one does.
    pub fn bound_key(self) -> Option<&'static str> {
        match self {
            Quantity::V => Some("max_speed"),
            Quantity::Omega => Some("max_turn_rate"),
            Quantity::Distance => Some("max_distance"),
            Quantity::Ur | Quantity::Ul => Some("max_voltage"),
            Quantity::X | Quantity::Y | Quantity::Theta => None,
        }
    }

    /// A number for the bus (1 to 8; 0 means none).
    pub fn code(self) -> u32 {
        Self::ALL
            .iter()
            .position(|q| *q == self)
            .map_or(0, |i| i as u32 + 1)
    }

    /// The quantity of a [`code`](Self::code).
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.get((code as usize).checked_sub(1)?).copied()
    }
}

/// A quantity of a robot that went out of bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericalFault {
    /// The robot.
    pub robot: u32,
    /// The tick at which it was found.
    pub tick: u64,
    /// The quantity.
    pub quantity: Quantity,
    /// Its value.
    pub value: f64,
    /// The bound it broke; `None` for a non-finite value.
    pub bound: Option<f64>,
}

impl std::fmt::Display for NumericalFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (q, unit) = (self.quantity.name(), self.quantity.unit());
        write!(
            f,
            "numerical fault: robot {} at tick {}: ",
            self.robot, self.tick
        )?;
        match self.bound {
            None => write!(f, "{q} = {} is not a finite number", self.value),
            Some(bound) => write!(
                f,
                "{q} = {:e} {unit} is beyond the sanity bound of ±{bound:e} {unit} \
                 (plant.sanity.{}); the run was stopped before this tick was logged",
                self.value,
                self.quantity.bound_key().unwrap_or("?")
            ),
        }
    }
}

impl std::error::Error for NumericalFault {}

impl SanityLimits {
    /// Checks the numbers a robot starts with: its pose (finite, within `max_distance` of the
    /// origin, heading within ±[`MAX_START_ANGLE`]) and, for a follower, its slot (separation
    /// finite and in `(0, max_distance]`, bearing finite and within ±[`MAX_START_ANGLE`]). The
    /// one check of a scenario's robots, of a follower that asks to join a running simulation,
    /// and of the pose the plant gives a joiner by default; the leader's existence is the
    /// caller's to check.
    pub fn check_start(&self, pose: Option<&Pose>, slot: Option<&Slot>) -> Result<(), BadStart> {
        let finite = |field, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(BadStart::NotFinite { field, value })
            }
        };
        let angle = |field, value: f64| {
            finite(field, value)?;
            if value.abs() > MAX_START_ANGLE {
                return Err(BadStart::Angle { field, value });
            }
            Ok(())
        };
        if let Some(p) = pose {
            finite(StartField::X, p.x)?;
            finite(StartField::Y, p.y)?;
            angle(StartField::Theta, p.theta)?;
            // As `check_state` bounds the distance, so that a start it accepts runs.
            if p.x.hypot(p.y) > self.max_distance {
                return Err(BadStart::TooFar {
                    x: p.x,
                    y: p.y,
                    bound: self.max_distance,
                });
            }
        }
        if let Some(s) = slot {
            finite(StartField::Separation, s.separation)?;
            if !(s.separation > 0.0 && s.separation <= self.max_distance) {
                return Err(BadStart::Separation {
                    value: s.separation,
                    bound: self.max_distance,
                });
            }
            angle(StartField::Bearing, s.bearing)?;
        }
        Ok(())
    }

    /// Checks robot `robot`'s state at tick `tick` (before it is measured and logged).
    pub fn check_state(&self, robot: u32, tick: u64, s: &BodyState) -> Result<(), NumericalFault> {
        let fault = |quantity, value, bound| NumericalFault {
            robot,
            tick,
            quantity,
            value,
            bound,
        };
        for (q, v) in [
            (Quantity::X, s.x),
            (Quantity::Y, s.y),
            (Quantity::Theta, s.theta),
            (Quantity::V, s.v),
            (Quantity::Omega, s.w),
        ] {
            if !v.is_finite() {
                return Err(fault(q, v, None));
            }
        }
        for (q, v, bound) in [
            (Quantity::V, s.v, self.max_speed),
            (Quantity::Omega, s.w, self.max_turn_rate),
            (Quantity::Distance, s.x.hypot(s.y), self.max_distance),
        ] {
            if v.abs() > bound {
                return Err(fault(q, v, Some(bound)));
            }
        }
        Ok(())
    }

    /// Checks the voltages `u = [u_r, u_l]` robot `robot`'s controller gave for tick `tick`.
    pub fn check_voltages(&self, robot: u32, tick: u64, u: [f64; 2]) -> Result<(), NumericalFault> {
        for (quantity, value) in [(Quantity::Ur, u[0]), (Quantity::Ul, u[1])] {
            let bound = if !value.is_finite() {
                None
            } else if value.abs() > self.max_voltage {
                Some(self.max_voltage)
            } else {
                continue;
            };
            return Err(NumericalFault {
                robot,
                tick,
                quantity,
                value,
                bound,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(v: f64) -> BodyState {
        BodyState {
            x: 1.0,
            y: -2.0,
            theta: 0.5,
            v,
            w: 0.1,
        }
    }

    #[test]
    fn sane_values_pass() {
        let l = SanityLimits::default();
        assert_eq!(l.check_state(0, 3, &state(1.5)), Ok(()));
        assert_eq!(l.check_voltages(0, 3, [577.2, -171.2]), Ok(()));
    }

    #[test]
    fn a_nan_names_robot_tick_and_quantity() {
        let l = SanityLimits::default();
        let mut s = state(1.0);
        s.theta = f64::NAN;
        let e = l.check_state(2, 41, &s).unwrap_err();
        assert_eq!((e.robot, e.tick, e.quantity), (2, 41, Quantity::Theta));
        assert_eq!(
            e.to_string(),
            "numerical fault: robot 2 at tick 41: theta = NaN is not a finite number"
        );
        let e = l.check_voltages(1, 7, [1.0, f64::INFINITY]).unwrap_err();
        assert_eq!((e.quantity, e.bound), (Quantity::Ul, None));
    }

    #[test]
    fn an_absurd_value_names_its_bound_and_key() {
        let l = SanityLimits::default();
        let e = l.check_voltages(1, 0, [-2.5e9, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "numerical fault: robot 1 at tick 0: u_r = -2.5e9 V is beyond the sanity bound of ±1e8 V \
             (plant.sanity.max_voltage); the run was stopped before this tick was logged"
        );
        let e = l.check_state(0, 9, &state(-1e7)).unwrap_err();
        assert_eq!((e.quantity, e.bound), (Quantity::V, Some(1e6)));
        let mut far = state(0.0);
        far.x = 3e9;
        assert_eq!(
            l.check_state(0, 9, &far).unwrap_err().quantity,
            Quantity::Distance
        );
    }

    #[test]
    fn a_start_is_finite_near_enough_and_its_angles_bounded() {
        let l = SanityLimits::default();
        let pose = |x, y, theta| Pose { x, y, theta };
        let slot = |separation, bearing| Slot {
            leader: 0,
            separation,
            bearing,
        };
        assert_eq!(
            l.check_start(Some(&pose(-2.5, 1.5, 0.0)), Some(&slot(2.0, 2.0))),
            Ok(())
        );
        assert_eq!(l.check_start(None, None), Ok(()));
        // Exactly at the bound is in, as in `check_state`.
        assert_eq!(l.check_start(Some(&pose(1e9, 0.0, 0.0)), None), Ok(()));
        assert_eq!(
            l.check_start(Some(&pose(1e10, 0.0, 0.0)), None),
            Err(BadStart::TooFar {
                x: 1e10,
                y: 0.0,
                bound: 1e9
            })
        );
        assert!(matches!(
            l.check_start(Some(&pose(0.0, f64::NAN, 0.0)), None),
            Err(BadStart::NotFinite {
                field: StartField::Y,
                ..
            })
        ));
        assert!(matches!(
            l.check_start(Some(&pose(0.0, 0.0, 1e16)), None),
            Err(BadStart::Angle {
                field: StartField::Theta,
                ..
            })
        ));
        for bad in [0.0, -2.0, 2e9] {
            assert!(matches!(
                l.check_start(None, Some(&slot(bad, 0.0))),
                Err(BadStart::Separation { .. })
            ));
        }
        assert!(matches!(
            l.check_start(None, Some(&slot(2.0, -1e300))),
            Err(BadStart::Angle {
                field: StartField::Bearing,
                ..
            })
        ));
    }

    #[test]
    fn quantities_survive_their_bus_code() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::from_code(q.code()), Some(q));
        }
        assert_eq!(Quantity::from_code(0), None);
        assert_eq!(Quantity::from_code(9), None);
    }
}
