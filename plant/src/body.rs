//! One robot body: its state, its friction, and its RK4 step (docs/model.md §1).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::dynamics::{derivative, StepInput};
use crate::params::{ActuatorModel, Friction, PlantParams};
use crate::rk4::rk4_step;
use crate::state::BodyState;

/// An axle-midpoint pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// `x`, in m.
    pub x: f64,
    /// `y`, in m.
    pub y: f64,
    /// Heading `theta`, in rad.
    pub theta: f64,
}

/// One robot body as the plant integrates it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Pose and body velocities.
    pub state: BodyState,
    /// This robot's friction coefficients.
    pub friction: Friction,
}

impl Body {
    /// A body at rest at `pose`.
    pub fn at_rest(pose: Pose, friction: Friction) -> Self {
        Self {
            state: BodyState {
                x: pose.x,
                y: pose.y,
                theta: pose.theta,
                v: 0.0,
                w: 0.0,
            },
            friction,
        }
    }

    /// Integrates the body over `[t_k, t_k + h]` with the voltages `u` held (zero-order hold) and
    /// `m`, `I` those at `t_k`; friction and `tau_d` are evaluated at each RK4 stage.
    pub fn step(
        &mut self,
        t_k: f64,
        h: f64,
        u: Vector2<f64>,
        params: &PlantParams,
        model: &ActuatorModel,
    ) {
        let (mass, inertia) = params.mass_inertia(t_k);
        let input = StepInput { u, mass, inertia };
        let friction = self.friction;
        let next = rk4_step(
            |t, s| derivative(t, s, &input, &friction, params, model),
            t_k,
            &self.state.to_vector(),
            h,
        );
        self.state = BodyState::from_vector(&next);
    }

    /// Front point `p_j = c_j + d e(theta_j)`, in m.
    pub fn front_point(&self, d: f64) -> Vector2<f64> {
        Vector2::new(self.state.x, self.state.y) + d * crate::angle::unit(self.state.theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::BodyParams;

    fn friction() -> Friction {
        Friction {
            mu1: 0.6,
            mu2: 0.3,
            mu3: 0.5,
            mu4: 0.7,
        }
    }

    /// Integrates 1 s with a smooth voltage (so the Coulomb term does not switch) and returns the
    /// final state.
    fn run(h: f64) -> BodyState {
        let params = PlantParams::default();
        let model = ActuatorModel::new(&BodyParams::default());
        let mut body = Body::at_rest(
            Pose {
                x: 0.0,
                y: 0.0,
                theta: 0.3,
            },
            friction(),
        );
        // Start moving so that v, w keep one sign: the Coulomb friction then stays smooth.
        body.state.v = 1.0;
        body.state.w = 0.5;
        let n = (1.0 / h).round() as usize;
        for k in 0..n {
            body.step(k as f64 * h, h, Vector2::new(20.0, 10.0), &params, &model);
        }
        body.state
    }

    #[test]
    fn rk4_on_the_body_is_fourth_order() {
        // Voltages are held over a step, so compare runs whose steps share the hold grid: a fine
        // reference with the same u everywhere is exact up to the RK4 error.
        // The motor's back-EMF pole is near -440 1/s, so RK4 is stable below h ~ 6 ms: compare
        // h = 2 ms and 1 ms against h = 0.01 ms.
        let reference = run(1e-5).to_vector();
        let e1 = (run(0.002).to_vector() - reference).norm();
        let e2 = (run(0.001).to_vector() - reference).norm();
        let ratio = e1 / e2;
        assert!(
            (12.0..20.0).contains(&ratio),
            "halving h cut the error {ratio} times (want about 16): {e1} -> {e2}"
        );
    }
}
