//! Numerical faults: a state or a command that is not finite, or so large that no robot of this
//! model could reach it (huge gains, an unstable law under development). The run stops with a
//! [`NumericalFault`] naming the robot, the tick and the quantity, instead of logging NaNs for
//! the rest of the run. SPEC is silent here; the bounds are this project's.

use serde::{Deserialize, Serialize};

use crate::dynamics::BodyState;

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

/// A quantity of a robot that went out of bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericalFault {
    /// The robot.
    pub robot: u32,
    /// The tick at which it was found.
    pub tick: u64,
    /// The quantity, as the log names it (`u_r`, `v`, `x`, ...).
    pub quantity: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Its value.
    pub value: f64,
    /// The bound it broke and the scenario key that sets it; `None` for a non-finite value.
    pub limit: Option<(f64, &'static str)>,
}

impl std::fmt::Display for NumericalFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Self {
            robot,
            tick,
            quantity,
            unit,
            value,
            limit,
        } = self;
        write!(f, "numerical fault: robot {robot} at tick {tick}: ")?;
        match limit {
            None => write!(f, "{quantity} = {value} is not a finite number"),
            Some((bound, key)) => write!(
                f,
                "{quantity} = {value:e} {unit} is beyond the sanity bound of ±{bound:e} {unit} \
                 (plant.sanity.{key}); the run was stopped before this tick was logged"
            ),
        }
    }
}

impl std::error::Error for NumericalFault {}

impl SanityLimits {
    /// Checks robot `robot`'s state at tick `tick` (before it is measured and logged).
    pub fn check_state(&self, robot: u32, tick: u64, s: &BodyState) -> Result<(), NumericalFault> {
        let fault = |quantity, unit, value, limit| NumericalFault {
            robot,
            tick,
            quantity,
            unit,
            value,
            limit,
        };
        for (q, unit, v) in [
            ("x", "m", s.x),
            ("y", "m", s.y),
            ("theta", "rad", s.theta),
            ("v", "m/s", s.v),
            ("omega", "rad/s", s.w),
        ] {
            if !v.is_finite() {
                return Err(fault(q, unit, v, None));
            }
        }
        let distance = s.x.hypot(s.y);
        for (q, unit, v, bound, key) in [
            ("v", "m/s", s.v, self.max_speed, "max_speed"),
            ("omega", "rad/s", s.w, self.max_turn_rate, "max_turn_rate"),
            (
                "distance from the origin",
                "m",
                distance,
                self.max_distance,
                "max_distance",
            ),
        ] {
            if v.abs() > bound {
                return Err(fault(q, unit, v, Some((bound, key))));
            }
        }
        Ok(())
    }

    /// Checks the voltages `u = [u_r, u_l]` robot `robot`'s controller gave for tick `tick`.
    pub fn check_voltages(&self, robot: u32, tick: u64, u: [f64; 2]) -> Result<(), NumericalFault> {
        for (q, v) in [("u_r", u[0]), ("u_l", u[1])] {
            let limit = if !v.is_finite() {
                None
            } else if v.abs() > self.max_voltage {
                Some((self.max_voltage, "max_voltage"))
            } else {
                continue;
            };
            return Err(NumericalFault {
                robot,
                tick,
                quantity: q,
                unit: "V",
                value: v,
                limit,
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
        assert_eq!((e.robot, e.tick, e.quantity), (2, 41, "theta"));
        assert_eq!(
            e.to_string(),
            "numerical fault: robot 2 at tick 41: theta = NaN is not a finite number"
        );
        let e = l.check_voltages(1, 7, [1.0, f64::INFINITY]).unwrap_err();
        assert_eq!((e.quantity, e.limit), ("u_l", None));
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
        assert_eq!((e.quantity, e.limit), ("v", Some((1e6, "max_speed"))));
        let mut far = state(0.0);
        far.x = 3e9;
        assert_eq!(
            l.check_state(0, 9, &far).unwrap_err().quantity,
            "distance from the origin"
        );
    }
}
