//! Parameters of the robot body and its DC motors (docs/model.md §1).
//!
//! The defaults are the paper's values; they are the only place those numbers are written.
//! Scenario files may override any of them.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Physical constants of one robot and its two DC motors, shared by all robots (docs/model.md §1).
///
/// Controllers know these nominal values (docs/model.md §5), except `mass` and `inertia`, which
/// only the plant uses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// `R`, the paper's distance between the driving wheels as it enters `B` and `X`, in m. Default 0.153.
    pub wheel_spacing: f64,
    /// `r`, wheel radius, in m. Default 0.03.
    pub wheel_radius: f64,
    /// `d`, distance from the axle midpoint to the front point `p_j`, in m. Default 0.25.
    pub front_offset: f64,
    /// `N`, gear ratio. Default 4.
    pub gear_ratio: f64,
    /// `R_a`, armature resistance, in ohm. Default 2.
    pub armature_resistance: f64,
    /// `K_b`, back-EMF constant, in V s/rad. Default 0.2.
    pub back_emf_constant: f64,
    /// `K_T`, torque constant, in N m/A. Default 0.5.
    pub torque_constant: f64,
    /// `m`, mass, in kg, before any load change. Default 4.
    pub mass: f64,
    /// `I`, moment of inertia about the centre, in kg m^2, before any load change. Default 2.5.
    pub inertia: f64,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            wheel_spacing: 0.153,
            wheel_radius: 0.03,
            front_offset: 0.25,
            gear_ratio: 4.0,
            armature_resistance: 2.0,
            back_emf_constant: 0.2,
            torque_constant: 0.5,
            mass: 4.0,
            inertia: 2.5,
        }
    }
}

/// The load change of docs/model.md §1: from `at` on, the plant uses `mass` and `inertia`.
///
/// The controllers are never told.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadChange {
    /// Time from which the new load applies (`t_k >= at`), in s. Default 5.
    pub at: f64,
    /// Mass after the change, in kg. Default 6.
    pub mass: f64,
    /// Moment of inertia after the change, in kg m^2. Default 4.
    pub inertia: f64,
}

impl Default for LoadChange {
    fn default() -> Self {
        Self {
            at: 5.0,
            mass: 6.0,
            inertia: 4.0,
        }
    }
}

/// The disturbance torque `tau_d(t) = amplitude [sin(t - shift); sin(t - shift)]`
/// (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbance {
    /// Amplitude, in N and N m. Default 0.1; 0 switches the disturbance off.
    pub amplitude: f64,
    /// Time shift, in s. Default 8.
    pub shift: f64,
}

impl Default for Disturbance {
    fn default() -> Self {
        Self {
            amplitude: 0.1,
            shift: 8.0,
        }
    }
}

impl Disturbance {
    /// `tau_d(t)`, in N (linear) and N m (angular).
    pub fn at(&self, t: f64) -> Vector2<f64> {
        let s = self.amplitude * (t - self.shift).sin();
        Vector2::new(s, s)
    }
}

/// Friction coefficients of one robot: `F(V) = [mu1 sgn(v) + mu2 v; mu3 sgn(w) + mu4 w]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Coulomb friction of the linear motion, in N.
    pub mu1: f64,
    /// Viscous friction of the linear motion, in N s/m.
    pub mu2: f64,
    /// Coulomb friction of the rotation, in N m.
    pub mu3: f64,
    /// Viscous friction of the rotation, in N m s/rad.
    pub mu4: f64,
}

impl Friction {
    /// `F(V)` of eq. (2), with `sgn(0) = 0`.
    pub fn force(&self, v: f64, w: f64) -> Vector2<f64> {
        Vector2::new(
            self.mu1 * crate::sgn(v) + self.mu2 * v,
            self.mu3 * crate::sgn(w) + self.mu4 * w,
        )
    }

    /// The coefficients as an array `[mu1, mu2, mu3, mu4]`.
    pub fn to_array(&self) -> [f64; 4] {
        [self.mu1, self.mu2, self.mu3, self.mu4]
    }
}

/// Everything the plant needs besides the per-robot friction and poses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantParams {
    /// Body and motor constants.
    pub body: BodyParams,
    /// The load change; `None` keeps `mass` and `inertia` for the whole run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_change: Option<LoadChange>,
    /// The disturbance torque.
    pub disturbance: Disturbance,
    /// Bounds past which the run stops as numerically broken (not the paper's; see
    /// [`crate::sanity`]).
    pub sanity: crate::sanity::SanityLimits,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            body: BodyParams::default(),
            load_change: Some(LoadChange::default()),
            disturbance: Disturbance::default(),
            sanity: crate::sanity::SanityLimits::default(),
        }
    }
}

impl PlantParams {
    /// `(m, I)` in force at time `t` (the load change applies for `t >= at`).
    pub fn mass_inertia(&self, t: f64) -> (f64, f64) {
        match self.load_change {
            Some(lc) if t >= lc.at => (lc.mass, lc.inertia),
            _ => (self.body.mass, self.body.inertia),
        }
    }
}

/// The actuator matrices and constants of eq. (2), derived from the nominal [`BodyParams`].
///
/// `B = (1/r) [[1, 1], [R, -R]]`, `X = (1/r) [[1, R], [1, -R]]`, `a1 = N^2 K_T K_b / R_a`,
/// `a2 = N K_T / R_a`, and for the controllers `alpha1 = a1 / a2` and `alpha2 = 1 / a2`
/// (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorModel {
    /// `B`, input matrix of eq. (2).
    pub b: Matrix2<f64>,
    /// `B^-1`.
    pub b_inv: Matrix2<f64>,
    /// `X`, wheel-speed matrix of eq. (2).
    pub x: Matrix2<f64>,
    /// `B X`, precomputed for the plant.
    pub bx: Matrix2<f64>,
    /// `a1 = N^2 K_T K_b / R_a`.
    pub a1: f64,
    /// `a2 = N K_T / R_a`.
    pub a2: f64,
    /// `alpha1 = a1 / a2 = N K_b`.
    pub alpha1: f64,
    /// `alpha2 = 1 / a2 = R_a / (N K_T)`.
    pub alpha2: f64,
}

impl ActuatorModel {
    /// The model of the given body; the body must be one [`try_new`](Self::try_new) accepts (a
    /// validated scenario's is).
    pub fn new(p: &BodyParams) -> Self {
        Self::try_new(p).expect("a validated body gives a regular actuator model")
    }

    /// The model of the given body, or `None` when its numbers make `B` singular or a constant
    /// zero or non-finite (say, a wheel spacing of 1e-320 or a radius of 1e308).
    pub fn try_new(p: &BodyParams) -> Option<Self> {
        let (r, big_r) = (p.wheel_radius, p.wheel_spacing);
        let b = Matrix2::new(1.0, 1.0, big_r, -big_r) / r;
        let x = Matrix2::new(1.0, big_r, 1.0, -big_r) / r;
        let b_inv = b.try_inverse()?;
        let a1 = p.gear_ratio * p.gear_ratio * p.torque_constant * p.back_emf_constant
            / p.armature_resistance;
        let a2 = p.gear_ratio * p.torque_constant / p.armature_resistance;
        let m = Self {
            b,
            b_inv,
            x,
            bx: b * x,
            a1,
            a2,
            alpha1: p.gear_ratio * p.back_emf_constant,
            alpha2: p.armature_resistance / (p.gear_ratio * p.torque_constant),
        };
        let regular = [m.a1, m.a2, m.alpha1, m.alpha2]
            .iter()
            .chain(m.b.iter())
            .chain(m.b_inv.iter())
            .chain(m.bx.iter())
            .all(|v| v.is_finite())
            && [m.a1, m.a2, m.alpha1, m.alpha2].iter().all(|v| *v != 0.0);
        regular.then_some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alphas_are_the_ratios_of_a1_a2() {
        let m = ActuatorModel::new(&BodyParams::default());
        assert!((m.alpha1 - m.a1 / m.a2).abs() < 1e-12);
        assert!((m.alpha2 - 1.0 / m.a2).abs() < 1e-12);
        assert!(((m.b * m.b_inv) - Matrix2::identity()).norm() < 1e-12);
    }

    #[test]
    fn load_change_applies_from_its_time_on() {
        let p = PlantParams::default();
        assert_eq!(p.mass_inertia(4.999), (4.0, 2.5));
        assert_eq!(p.mass_inertia(5.0), (6.0, 4.0));
        let none = PlantParams {
            load_change: None,
            ..p
        };
        assert_eq!(none.mass_inertia(7.0), (4.0, 2.5));
    }

    #[test]
    fn friction_is_zero_coulomb_at_rest() {
        let f = Friction {
            mu1: 0.2,
            mu2: 0.4,
            mu3: 0.3,
            mu4: 0.1,
        };
        assert_eq!(f.force(0.0, 0.0), Vector2::zeros());
        assert_eq!(f.force(1.0, -1.0), Vector2::new(0.2 + 0.4, -0.3 - 0.1));
    }
}
