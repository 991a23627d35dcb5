//! Angle helpers of the conventions of docs/model.md.

use std::f64::consts::{PI, TAU};

/// `wrap(a)`: the angle `a` (rad) mapped into `(-pi, pi]`.
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU); // [0, 2 pi], 2 pi only by rounding
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// Sign with `sgn(0) = 0` (docs/model.md, Conventions), unlike `f64::signum`, which gives
/// `signum(0.0) = 1`.
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `e(a) = (cos a, sin a)`, the unit vector at angle `a`.
pub fn unit(a: f64) -> nalgebra::Vector2<f64> {
    let (s, c) = a.sin_cos();
    nalgebra::Vector2::new(c, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_lands_in_half_open_interval() {
        for i in -2000..=2000 {
            let a = i as f64 * 0.01 - 0.005;
            let w = wrap(a);
            assert!(w > -PI && w <= PI, "wrap({a}) = {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9);
        }
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert_eq!(wrap(3.0 * PI), PI);
        assert_eq!(wrap(0.0), 0.0);
    }

    #[test]
    fn sgn_of_zero_is_zero() {
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-0.0), 0.0);
        assert_eq!(sgn(1e-300), 1.0);
        assert_eq!(sgn(-3.0), -1.0);
    }
}
