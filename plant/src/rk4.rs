//! The classic fourth-order Runge-Kutta step (docs/model.md §1, Integration).

use nalgebra::SVector;

/// One classic RK4 step of `y' = f(t, y)` from `t` to `t + h`.
///
/// `y(t + h) = y + h/6 (k1 + 2 k2 + 2 k3 + k4)` with the stages evaluated at `t`, `t + h/2`,
/// `t + h/2` and `t + h`.
pub fn rk4_step<const N: usize>(
    f: impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    y: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let half = 0.5 * h;
    let k1 = f(t, y);
    let k2 = f(t + half, &(y + k1 * half));
    let k3 = f(t + half, &(y + k2 * half));
    let k4 = f(t + h, &(y + k3 * h));
    y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn harmonic_oscillator_is_fourth_order() {
        // y'' = -y, exact solution cos t.
        let f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let err = |h: f64| {
            let n = (2.0 / h).round() as usize;
            let mut y = Vector2::new(1.0, 0.0);
            for k in 0..n {
                y = rk4_step(f, k as f64 * h, &y, h);
            }
            (y[0] - 2.0f64.cos()).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}");
    }
}
