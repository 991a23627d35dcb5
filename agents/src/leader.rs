//! The leader law, eqs. (28)-(33) (docs/model.md §3): tracking of the virtual reference robot.

use nalgebra::Vector2;
use plant::wrap;
use serde::{Deserialize, Serialize};

use crate::adaptation::{AdaptationRates, AdaptiveVoltage};
use crate::controller::{
    AdaptationDiagnostics, ControlError, ControlOutput, Controller, Diagnostics, Observation,
    ReferenceSample,
};
use crate::reference::{ReferencePose, ReferenceSpec};

/// Gains of the leader law; the defaults are the paper's (docs/model.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeaderGains {
    /// `k1`, on `e1` in `v_c`. Default 12.
    pub k1: f64,
    /// `k2`, on `v_r e2` in `w_c` and in `varpi`. Default 11.
    pub k2: f64,
    /// `k3`, on `v_r sin(e3)` in `w_c`. Default 6.65.
    pub k3: f64,
    /// `eta1`, adaptation rate of `W1_hat`. Default 0.01.
    pub eta1: f64,
    /// `eta2`, adaptation rate of `W2_hat`. Default 0.01.
    pub eta2: f64,
    /// `eta3`, adaptation rate of `rho_hat`. Default 0.01.
    pub eta3: f64,
}

impl Default for LeaderGains {
    fn default() -> Self {
        Self {
            k1: 12.0,
            k2: 11.0,
            k3: 6.65,
            eta1: 0.01,
            eta2: 0.01,
            eta3: 0.01,
        }
    }
}

impl LeaderGains {
    /// The adaptation rates.
    pub fn rates(&self) -> AdaptationRates {
        AdaptationRates {
            eta1: self.eta1,
            eta2: self.eta2,
            eta3: self.eta3,
        }
    }
}

/// The paper's leader controller: owns the virtual reference robot.
#[derive(Clone, Debug)]
pub struct LeaderLaw {
    gains: LeaderGains,
    reference: ReferenceSpec,
    h: f64,
    /// Reference pose at the next tick to be stepped.
    pub q_r: ReferencePose,
    voltage: AdaptiveVoltage,
}

impl LeaderLaw {
    /// A leader at tick 0, its reference at the reference's start.
    pub fn new(
        gains: LeaderGains,
        reference: ReferenceSpec,
        h: f64,
        voltage: AdaptiveVoltage,
    ) -> Self {
        Self {
            q_r: reference.start(),
            gains,
            reference,
            h,
            voltage,
        }
    }

    /// The errors `e = Rot(theta)^T (q_r - q)` with `e3 = wrap(theta_r - theta)`, eq. (28).
    pub fn errors(q_r: &ReferencePose, x: f64, y: f64, theta: f64) -> [f64; 3] {
        let (s, c) = theta.sin_cos();
        let (dx, dy) = (q_r.x - x, q_r.y - y);
        [c * dx + s * dy, -s * dx + c * dy, wrap(q_r.theta - theta)]
    }
}

impl Controller for LeaderLaw {
    fn law(&self) -> &'static str {
        "paper-leader"
    }

    fn step(&mut self, obs: &Observation) -> Result<ControlOutput, ControlError> {
        let g = &self.gains;
        let own = &obs.own;
        let (v_r, w_r) = self.reference.velocity(obs.t);
        let e = Self::errors(&self.q_r, own.x, own.y, own.theta);
        // V_c, eq. (28).
        let vc = Vector2::new(
            v_r * e[2].cos() + g.k1 * e[0],
            w_r + g.k2 * v_r * e[1] + g.k3 * v_r * e[2].sin(),
        );
        let ec = vc - Vector2::new(own.v, own.w);
        let varpi = Vector2::new(e[0], e[2].sin() / g.k2);
        let (u, nn) = self.voltage.voltages(vc, ec, varpi);

        // Step 3: the reference moves on to t_{k+1}.
        let t_next = (obs.tick + 1) as f64 * self.h;
        self.q_r = self.reference.advance(self.q_r, obs.t, t_next, self.h);

        Ok(ControlOutput {
            u,
            diagnostics: Diagnostics {
                e: Some(e),
                vc: Some([vc[0], vc[1]]),
                adaptation: Some(AdaptationDiagnostics {
                    w1_norm: nn.w1_norm,
                    w2_norm: nn.w2_norm,
                    rho_hat: nn.rho_hat,
                }),
                warning: None,
            },
        })
    }

    /// `x_r, y_r, theta_r`, then the adaptive state.
    fn save(&self) -> Vec<f64> {
        let mut out = vec![self.q_r.x, self.q_r.y, self.q_r.theta];
        self.voltage.save(&mut out);
        out
    }

    fn restore(&mut self, state: &[f64]) -> Result<(), ControlError> {
        let want = 3 + self.voltage.saved_len();
        if state.len() != want {
            return Err(ControlError::BadState {
                law: self.law(),
                got: state.len(),
                want,
            });
        }
        self.q_r = ReferencePose {
            x: state[0],
            y: state[1],
            theta: state[2],
        };
        self.voltage.restore(&state[3..]);
        Ok(())
    }

    /// `q_r(t_k)` and `v_r(t_k), w_r(t_k)`: the reference this leader tracks at tick `tick`.
    fn reference_sample(&self, tick: u64) -> Option<ReferenceSample> {
        let (v, w) = self.reference.velocity(tick as f64 * self.h);
        Some(ReferenceSample {
            tick,
            x: self.q_r.x,
            y: self.q_r.y,
            theta: self.q_r.theta,
            v,
            w,
        })
    }
}
