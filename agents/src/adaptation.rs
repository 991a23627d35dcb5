//! The voltage law shared by both controllers and its adaptation laws (16)-(18)
//! (docs/model.md §5).
//!
//! `u = alpha1 X V_c + alpha2 B^-1 (varpi + f_hat + rho_hat sgn(e_c))`, with the RBF estimate
//! `f_hat` and the robust gain `rho_hat`, both adapted by explicit Euler after `u_k`.

use nalgebra::Vector2;
use plant::{sgn, ActuatorModel};

use crate::rbf::{dot, RbfLayer, INPUT_DIM};

/// Adaptation rates `eta1, eta2, eta3` of (16)-(18).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptationRates {
    /// `eta1`, rate of `W1_hat`.
    pub eta1: f64,
    /// `eta2`, rate of `W2_hat`.
    pub eta2: f64,
    /// `eta3`, rate of `rho_hat`.
    pub eta3: f64,
}

/// What the voltage law reports besides `u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveDiagnostics {
    /// `|W1_hat|_2` after this tick's update.
    pub w1_norm: f64,
    /// `|W2_hat|_2` after this tick's update.
    pub w2_norm: f64,
    /// `rho_hat` after this tick's update.
    pub rho_hat: f64,
}

/// The adaptive voltage law: the RBF network, its weights, `rho_hat` and the stored `V_c(k-1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveVoltage {
    layer: RbfLayer,
    rates: AdaptationRates,
    model: ActuatorModel,
    h: f64,
    use_nn: bool,
    voltage_limit: Option<f64>,
    /// `W1_hat`, weights of the first output.
    pub w1: Vec<f64>,
    /// `W2_hat`, weights of the second output.
    pub w2: Vec<f64>,
    /// `rho_hat`, the robust gain estimate.
    pub rho: f64,
    /// `V_c(k-1)`, for the backward difference; `None` before the first tick.
    pub prev_vc: Option<Vector2<f64>>,
    scratch_h: Vec<f64>,
}

impl AdaptiveVoltage {
    /// A fresh law: all estimates 0, no previous `V_c`.
    ///
    /// `use_nn = false` is the ablation of docs/model.md §7 (`f_hat = 0` and `rho_hat = 0` in `u`,
    /// the adaptation still runs). `voltage_limit` clamps each voltage to `[-limit, limit]` V
    /// (opt-in; the paper has none).
    pub fn new(
        layer: RbfLayer,
        rates: AdaptationRates,
        model: ActuatorModel,
        h: f64,
        use_nn: bool,
        voltage_limit: Option<f64>,
    ) -> Self {
        let n = layer.len();
        Self {
            layer,
            rates,
            model,
            h,
            use_nn,
            voltage_limit,
            w1: vec![0.0; n],
            w2: vec![0.0; n],
            rho: 0.0,
            prev_vc: None,
            scratch_h: vec![0.0; n],
        }
    }

    /// Number of RBF units.
    pub fn units(&self) -> usize {
        self.layer.len()
    }

    /// Computes `u_k` from `V_c(k)`, `e_c(k) = V_c - V` and `varpi(k)`, then updates `W1_hat`,
    /// `W2_hat`, `rho_hat` and the stored `V_c` (docs/model.md §7, steps 2 and 3).
    ///
    /// The network input is `x = [e_c1; e_c2; v_c'; w_c']` with `V_c'` the backward difference
    /// `(V_c(k) - V_c(k-1)) / h`, zero at the first tick (docs/model.md §5 **[choice]**).
    pub fn voltages(
        &mut self,
        vc: Vector2<f64>,
        ec: Vector2<f64>,
        varpi: Vector2<f64>,
    ) -> (Vector2<f64>, AdaptiveDiagnostics) {
        let vc_dot = match self.prev_vc {
            Some(prev) => (vc - prev) / self.h,
            None => Vector2::zeros(),
        };
        let x: [f64; INPUT_DIM] = [ec[0], ec[1], vc_dot[0], vc_dot[1]];
        self.layer.activate(&x, &mut self.scratch_h);
        let hv = &self.scratch_h;

        // Eq. (15) with the estimates of tick k.
        let robust = if self.use_nn {
            let f_hat = Vector2::new(dot(&self.w1, hv), dot(&self.w2, hv));
            f_hat + self.rho * Vector2::new(sgn(ec[0]), sgn(ec[1]))
        } else {
            Vector2::zeros()
        };
        let mut u = self.model.alpha1 * (self.model.x * vc)
            + self.model.alpha2 * (self.model.b_inv * (varpi + robust));
        if let Some(limit) = self.voltage_limit {
            u = u.map(|ui| ui.clamp(-limit, limit));
        }

        // Adaptation (16)-(18), explicit Euler.
        let (g1, g2) = (
            self.h * self.rates.eta1 * ec[0],
            self.h * self.rates.eta2 * ec[1],
        );
        for ((w1, w2), hk) in self.w1.iter_mut().zip(self.w2.iter_mut()).zip(hv) {
            *w1 += g1 * hk;
            *w2 += g2 * hk;
        }
        self.rho += self.h * self.rates.eta3 * ec.norm();
        self.prev_vc = Some(vc);

        let diag = AdaptiveDiagnostics {
            w1_norm: dot(&self.w1, &self.w1).sqrt(),
            w2_norm: dot(&self.w2, &self.w2).sqrt(),
            rho_hat: self.rho,
        };
        (u, diag)
    }

    /// The adaptive state as flat numbers: `has_prev, prev_vc (2), rho, W1 (n), W2 (n)`.
    pub fn save(&self, out: &mut Vec<f64>) {
        let prev = self.prev_vc.unwrap_or_else(Vector2::zeros);
        out.push(if self.prev_vc.is_some() { 1.0 } else { 0.0 });
        out.extend_from_slice(&[prev[0], prev[1], self.rho]);
        out.extend_from_slice(&self.w1);
        out.extend_from_slice(&self.w2);
    }

    /// Number of numbers [`save`](Self::save) writes.
    pub fn saved_len(&self) -> usize {
        4 + 2 * self.units()
    }

    /// Restores what [`save`](Self::save) wrote; `state` has exactly
    /// [`saved_len`](Self::saved_len) numbers.
    pub fn restore(&mut self, state: &[f64]) {
        let n = self.units();
        self.prev_vc = (state[0] != 0.0).then(|| Vector2::new(state[1], state[2]));
        self.rho = state[3];
        self.w1.copy_from_slice(&state[4..4 + n]);
        self.w2.copy_from_slice(&state[4 + n..4 + 2 * n]);
    }
}
