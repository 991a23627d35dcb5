//! Numerical faults: a state or a command that is not finite, or so large that no robot of this
//! model could reach it (huge gains, an unstable law under development). The run stops with a
//! [`NumericalFault`] naming the robot, the tick and the quantity, instead of logging NaNs for
//! the rest of the run. SPEC is silent here; the bounds are this project's.

use serde::{Deserialize, Serialize};

use crate::state::BodyState;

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
    fn quantities_survive_their_bus_code() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::from_code(q.code()), Some(q));
        }
        assert_eq!(Quantity::from_code(0), None);
        assert_eq!(Quantity::from_code(9), None);
    }
}
