//! `slot-tracker`: a follower law that is not the paper's, as a complete agent process.
//!
//! The follower steers its front point `p_j = c_j + d e(theta_j)` to its slot
//! `p* = c_i + l_d e(theta_i + psi_d)` with a kinematic law, feeding forward the slot's own
//! velocity, and turns the velocity command into voltages with the paper's actuator inversion
//! without the adaptive terms:
//!
//! ```text
//! p* - p_j = l_d e(theta_i + psi_d) - l_ij e(theta_i + psi_ij)       (from the sensed l, psi)
//! p*'      = v_i e(theta_i) + l_d w_i e_perp(theta_i + psi_d)        (from the leader's share)
//! p_j'     = p*' + k (p* - p_j)                                      (wanted front-point velocity)
//! V_c      = [e(theta_j) . p_j';  e_perp(theta_j) . p_j' / d]        (front-point kinematics)
//! u        = alpha1 X V_c + alpha2 B^-1 k_v (V_c - V_j)
//! ```
//!
//! The slot error, in the follower's frame, decays as `exp(-k t)` while the velocity loop
//! keeps up. Parameters (`controller = { law = "slot-tracker", k = 4.0, k_v = 20.0 }`): `k` in
//! 1/s, default 4; `k_v` in N s/m, default 20. It logs `e1, e2` (the slot error in the
//! follower's frame, m), `e3 = wrap(theta_i - theta_j)` (rad) and `V_c`; it has no adaptive
//! estimates, so `adaptation.csv` stays empty for it.

use std::process::ExitCode;

use agent_runtime::agents::{ControlError, ControlOutput, Controller, Diagnostics, Observation};
use agent_runtime::nalgebra::Vector2;
use agent_runtime::plant::{angle::unit, wrap, ActuatorModel};
use agent_runtime::{toml, Robot};
use serde::Deserialize;

fn main() -> ExitCode {
    agent_runtime::try_run(|robot| Ok(Box::new(SlotTracker::new(robot)?)))
}

/// The law's parameters, from the scenario's `controller` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default = "default_k")]
    k: f64,
    #[serde(default = "default_k_v")]
    k_v: f64,
}

fn default_k() -> f64 {
    4.0
}

fn default_k_v() -> f64 {
    20.0
}

/// The slot-tracking follower.
struct SlotTracker {
    separation: f64,
    bearing: f64,
    d: f64,
    k: f64,
    k_v: f64,
    model: ActuatorModel,
}

impl SlotTracker {
    fn new(robot: &Robot) -> Result<Self, String> {
        let slot = robot
            .slot()
            .ok_or("slot-tracker is a follower law: the robot has no leader")?;
        let p: Params = toml::Value::Table(robot.params())
            .try_into()
            .map_err(|e: toml::de::Error| format!("controller `slot-tracker`: {}", e.message()))?;
        if !(p.k > 0.0 && p.k.is_finite() && p.k_v >= 0.0 && p.k_v.is_finite()) {
            return Err(format!(
                "controller `slot-tracker`: k must be > 0 and k_v >= 0 (got {} and {})",
                p.k, p.k_v
            ));
        }
        let body = &robot.scenario.plant.body;
        Ok(Self {
            separation: slot.separation,
            bearing: slot.bearing,
            d: body.front_offset,
            k: p.k,
            k_v: p.k_v,
            model: ActuatorModel::new(body),
        })
    }
}

fn perp(a: f64) -> Vector2<f64> {
    Vector2::new(-a.sin(), a.cos())
}

impl Controller for SlotTracker {
    fn law(&self) -> &'static str {
        "slot-tracker"
    }

    fn step(&mut self, obs: &Observation) -> Result<ControlOutput, ControlError> {
        let leader = obs
            .leader
            .ok_or(ControlError::MissingLeader { tick: obs.tick })?;
        let own = &obs.own;
        let (theta_i, theta_j) = (leader.theta, own.theta);
        let error = self.separation * unit(theta_i + self.bearing)
            - leader.sensed.separation * unit(theta_i + leader.sensed.bearing);
        let slot_velocity =
            leader.v * unit(theta_i) + self.separation * leader.w * perp(theta_i + self.bearing);
        let wanted = slot_velocity + self.k * error;
        let vc = Vector2::new(
            unit(theta_j).dot(&wanted),
            perp(theta_j).dot(&wanted) / self.d,
        );
        let v = Vector2::new(own.v, own.w);
        let m = &self.model;
        let u = m.alpha1 * (m.x * vc) + m.alpha2 * (m.b_inv * (self.k_v * (vc - v)));
        Ok(ControlOutput {
            u,
            diagnostics: Diagnostics {
                e: Some([
                    unit(theta_j).dot(&error),
                    perp(theta_j).dot(&error),
                    wrap(theta_i - theta_j),
                ]),
                vc: Some([vc[0], vc[1]]),
                ..Diagnostics::default()
            },
        })
    }

    fn save(&self) -> Vec<f64> {
        Vec::new()
    }

    fn restore(&mut self, state: &[f64]) -> Result<(), ControlError> {
        match state.len() {
            0 => Ok(()),
            got => Err(ControlError::BadState {
                law: "slot-tracker",
                got,
                want: 0,
            }),
        }
    }
}
