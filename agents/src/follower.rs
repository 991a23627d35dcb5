//! The follower law, eqs. (4)-(18) (docs/model.md §4): separation-bearing control to a leader.

use nalgebra::Vector2;
use plant::wrap;
use serde::{Deserialize, Serialize};

use crate::adaptation::{AdaptationRates, AdaptiveVoltage};
use crate::controller::{
    AdaptationDiagnostics, ControlError, ControlOutput, Controller, Diagnostics, Observation,
};

/// Gains of the follower law; the defaults are the paper's (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FollowerGains {
    /// `k1`, on `e1` in `v_c`. Default 5.
    pub k1: f64,
    /// `k2`, on `e2` in `theta_jr'` and in `varpi`. Default 5.
    pub k2: f64,
    /// `k3`, on `e3` in `w_c` and in `varpi`. Default 15.
    pub k3: f64,
    /// `eta1`, adaptation rate of `W1_hat`. Default 0.01.
    pub eta1: f64,
    /// `eta2`, adaptation rate of `W2_hat`. Default 0.01.
    pub eta2: f64,
    /// `eta3`, adaptation rate of `rho_hat`. Default 0.01.
    pub eta3: f64,
}

impl Default for FollowerGains {
    fn default() -> Self {
        Self {
            k1: 5.0,
            k2: 5.0,
            k3: 15.0,
            eta1: 0.01,
            eta2: 0.01,
            eta3: 0.01,
        }
    }
}

impl FollowerGains {
    /// The adaptation rates.
    pub fn rates(&self) -> AdaptationRates {
        AdaptationRates {
            eta1: self.eta1,
            eta2: self.eta2,
            eta3: self.eta3,
        }
    }
}

/// The follower's kinematic quantities at one tick, eqs. (4), (5) and (8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerKinematics {
    /// `e1, e2, e3`, eq. (4).
    pub e: [f64; 3],
    /// `theta_jr'`, eq. (5), in rad/s.
    pub theta_jr_dot: f64,
    /// `V_c = [v_c; w_c]`, eq. (8).
    pub vc: Vector2<f64>,
}

/// The paper's follower controller for robot `j` with leader `i`.
#[derive(Clone, Debug)]
pub struct FollowerLaw {
    gains: FollowerGains,
    /// Desired separation `l_d`, in m.
    pub separation_d: f64,
    /// Desired bearing `psi_d`, in rad.
    pub bearing_d: f64,
    d: f64,
    h: f64,
    /// `theta_jr`, the reference orientation of eq. (5); `None` until the first tick, which sets
    /// it to the robot's heading (docs/model.md §4 **[choice]**).
    pub theta_jr: Option<f64>,
    voltage: AdaptiveVoltage,
}

impl FollowerLaw {
    /// A follower keeping separation `separation_d` (m) and bearing `bearing_d` (rad) to its
    /// leader; `d` is the front-point offset.
    pub fn new(
        gains: FollowerGains,
        separation_d: f64,
        bearing_d: f64,
        d: f64,
        h: f64,
        voltage: AdaptiveVoltage,
    ) -> Self {
        Self {
            gains,
            separation_d,
            bearing_d,
            d,
            h,
            theta_jr: None,
            voltage,
        }
    }

    /// Eqs. (4), (5) and (8) for the observation `obs` of the follower and `leader`, with the
    /// reference orientation `theta_jr`.
    pub fn kinematics(
        &self,
        obs: &Observation,
        leader: &crate::controller::LeaderObservation,
        theta_jr: f64,
    ) -> FollowerKinematics {
        let g = &self.gains;
        let (l_d, psi_d, d) = (self.separation_d, self.bearing_d, self.d);
        let (l, psi) = (leader.sensed.separation, leader.sensed.bearing);
        let theta_ij = leader.theta - obs.own.theta;
        let gamma_d = psi_d + theta_ij;
        let e1 = l_d * gamma_d.cos() - l * (psi + theta_ij).cos();
        let e2 = l_d * gamma_d.sin() - l * (psi + theta_ij).sin();
        let e3 = wrap(theta_jr - obs.own.theta);
        // Eq. (5), with theta_ijr wrapped; the paper's mu_j uses the leader's v_i (a typo: see
        // docs/model.md, Deviations).
        let theta_jr_dot = (leader.w * l_d * gamma_d.cos()
            + leader.v * wrap(leader.theta - theta_jr).sin()
            + g.k2 * e2)
            / d;
        let vc = Vector2::new(
            leader.v * theta_ij.cos() + g.k1 * e1 - leader.w * l_d * gamma_d.sin(),
            theta_jr_dot + g.k3 * e3 / d,
        );
        FollowerKinematics {
            e: [e1, e2, e3],
            theta_jr_dot,
            vc,
        }
    }
}

impl Controller for FollowerLaw {
    fn law(&self) -> &'static str {
        "paper-follower"
    }

    fn step(&mut self, obs: &Observation) -> Result<ControlOutput, ControlError> {
        let leader = obs
            .leader
            .ok_or(ControlError::MissingLeader { tick: obs.tick })?;
        let theta_jr = *self.theta_jr.get_or_insert(obs.own.theta);
        let kin = self.kinematics(obs, &leader, theta_jr);
        let g = &self.gains;
        let [e1, e2, e3] = kin.e;
        let ec = kin.vc - Vector2::new(obs.own.v, obs.own.w);
        let varpi = Vector2::new(g.k2 * e1, self.d * (g.k2 * e2 + g.k3 * e3));
        let (u, nn) = self.voltage.voltages(kin.vc, ec, varpi);

        // Step 3: theta_jr(k+1) = theta_jr(k) + h theta_jr'(k).
        self.theta_jr = Some(theta_jr + self.h * kin.theta_jr_dot);

        Ok(ControlOutput {
            u,
            diagnostics: Diagnostics {
                e: Some(kin.e),
                vc: Some([kin.vc[0], kin.vc[1]]),
                adaptation: Some(AdaptationDiagnostics {
                    w1_norm: nn.w1_norm,
                    w2_norm: nn.w2_norm,
                    rho_hat: nn.rho_hat,
                }),
                warning: None,
            },
        })
    }

    /// `has_theta_jr, theta_jr`, then the adaptive state.
    fn save(&self) -> Vec<f64> {
        let mut out = vec![
            if self.theta_jr.is_some() { 1.0 } else { 0.0 },
            self.theta_jr.unwrap_or(0.0),
        ];
        self.voltage.save(&mut out);
        out
    }

    fn restore(&mut self, state: &[f64]) -> Result<(), ControlError> {
        let want = 2 + self.voltage.saved_len();
        if state.len() != want {
            return Err(ControlError::BadState {
                law: self.law(),
                got: state.len(),
                want,
            });
        }
        self.theta_jr = (state[0] != 0.0).then_some(state[1]);
        self.voltage.restore(&state[2..]);
        Ok(())
    }
}
