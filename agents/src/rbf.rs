//! The radial-basis-function network of eqs. (13)-(14) (docs/model.md §5).

use serde::{Deserialize, Serialize};

/// Shape of the RBF network; the defaults are docs/model.md §5's **[choice]**.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RbfSettings {
    /// Number of Gaussian units. Default 7.
    pub units: usize,
    /// `s` of the first centre `c_1 = s (1, 1, 1, 1)`. Default -5.
    pub centre_min: f64,
    /// `s` of the last centre; the others are evenly spaced between. Default 5.
    pub centre_max: f64,
    /// Width `b` of every unit. Default 8.
    pub width: f64,
}

impl Default for RbfSettings {
    fn default() -> Self {
        Self {
            units: 7,
            centre_min: -5.0,
            centre_max: 5.0,
            width: 8.0,
        }
    }
}

/// Dimension of the network input `x = [e_c1; e_c2; v_c'; w_c']`.
pub const INPUT_DIM: usize = 4;

/// The Gaussian layer `H_k(x) = exp(-|x - c_k|^2 / (2 b^2))`, eq. (13), with centres
/// `c_k = s_k (1, 1, 1, 1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfLayer {
    centres: Vec<f64>,
    two_b_squared: f64,
}

impl RbfLayer {
    /// The layer of the given settings (`units >= 1`).
    pub fn new(s: &RbfSettings) -> Self {
        let n = s.units;
        let centres = (0..n)
            .map(|k| {
                if n == 1 {
                    0.5 * (s.centre_min + s.centre_max)
                } else {
                    s.centre_min + k as f64 * (s.centre_max - s.centre_min) / (n - 1) as f64
                }
            })
            .collect();
        Self {
            centres,
            two_b_squared: 2.0 * s.width * s.width,
        }
    }

    /// Number of units.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Whether the layer has no unit.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// The scalar `s_k` of each centre `c_k = s_k (1, 1, 1, 1)`.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// Writes `H(x)` into `h` (length [`len`](Self::len)).
    pub fn activate(&self, x: &[f64; INPUT_DIM], h: &mut [f64]) {
        for (hk, &c) in h.iter_mut().zip(&self.centres) {
            let dist2: f64 = x.iter().map(|xi| (xi - c) * (xi - c)).sum();
            *hk = (-dist2 / self.two_b_squared).exp();
        }
    }
}

/// `W . H`, the output of one network, eq. (14).
pub fn dot(w: &[f64], h: &[f64]) -> f64 {
    w.iter().zip(h).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_centres_are_evenly_spaced_on_minus_five_to_five() {
        let layer = RbfLayer::new(&RbfSettings::default());
        let want = [
            -5.0,
            -10.0 / 3.0,
            -5.0 / 3.0,
            0.0,
            5.0 / 3.0,
            10.0 / 3.0,
            5.0,
        ];
        for (c, w) in layer.centres().iter().zip(want) {
            assert!((c - w).abs() < 1e-15, "{c} vs {w}");
        }
    }

    #[test]
    fn unit_is_one_at_its_centre_and_falls_off_with_width() {
        let layer = RbfLayer::new(&RbfSettings::default());
        let mut h = vec![0.0; layer.len()];
        layer.activate(&[0.0; 4], &mut h);
        assert_eq!(h[3], 1.0);
        // |x - c_0|^2 = 4 * 25 = 100, 2 b^2 = 128.
        assert!((h[0] - (-100.0f64 / 128.0).exp()).abs() < 1e-15);
        assert_eq!(h[0], h[6]);
    }
}
