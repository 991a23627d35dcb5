//! The body dynamics of eq. (2) with `C = 0`, and the axle-midpoint kinematics (docs/model.md §1).

use nalgebra::{SVector, Vector2};

use crate::params::{ActuatorModel, Friction, PlantParams};

/// What is held constant over one step `[t_k, t_{k+1}]`: the voltages `u_k` (zero-order hold) and
/// the mass and inertia in force at `t_k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput {
    /// `u = [u_r; u_l]`, right and left motor voltages, in V.
    pub u: Vector2<f64>,
    /// `m` at `t_k`, in kg.
    pub mass: f64,
    /// `I` at `t_k`, in kg m^2.
    pub inertia: f64,
}

/// Time derivative of `(x, y, theta, v, w)`:
/// `x' = v cos(theta)`, `y' = v sin(theta)`, `theta' = w` and
/// `M V' = -a1 B X V + a2 B u - F(V) - tau_d(t)` with `M = diag(m, I - m d^2)`, eq. (2).
pub fn derivative(
    t: f64,
    s: &SVector<f64, 5>,
    input: &StepInput,
    friction: &Friction,
    params: &PlantParams,
    model: &ActuatorModel,
) -> SVector<f64, 5> {
    let (theta, v, w) = (s[2], s[3], s[4]);
    let vel = Vector2::new(v, w);
    let rhs = -model.a1 * (model.bx * vel) + model.a2 * (model.b * input.u)
        - friction.force(v, w)
        - params.disturbance.at(t);
    let d = params.body.front_offset;
    let m11 = input.mass;
    let m22 = input.inertia - input.mass * d * d;
    SVector::<f64, 5>::new(
        v * theta.cos(),
        v * theta.sin(),
        w,
        rhs[0] / m11,
        rhs[1] / m22,
    )
}
