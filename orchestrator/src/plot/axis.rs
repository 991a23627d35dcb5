//! Axis ranges for any finite data. The plotting library's tick generation needs a range that is
//! finite, not empty, and not so narrow or so wide that its arithmetic breaks down: a span of
//! `1e308 - (-1e308)` overflows to infinity and its tick loop then never ends, and a range that
//! rounding makes empty has no ticks to find. So the values are drawn in units of a power of ten
//! ([`Axis::unit`]) when they are huge or tiny, which brings every range within `[-10, 10]`, and
//! a range is padded to a width its magnitude can resolve. The paper's runs (values between
//! 1e-3 and 1e6) are drawn in their own units.

/// Values whose largest magnitude is within this range are drawn in their own units.
const PLAIN: std::ops::RangeInclusive<f64> = 1e-3..=1e6;

/// Below this magnitude a value is drawn as zero (a power of ten that small is not an `f64`).
const NEGLIGIBLE: f64 = 1e-300;

/// One axis: the range drawn, in units of `unit`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// Lower end, in units of `unit`.
    pub lo: f64,
    /// Upper end, in units of `unit`.
    pub hi: f64,
    /// The power of ten the values are divided by (1 for plain values).
    pub unit: f64,
}

impl Axis {
    /// The unit for values of largest magnitude `m`: 1 for plain or negligible ones, else the
    /// power of ten `10^floor(log10 m)`.
    pub fn unit_for(m: f64) -> f64 {
        if !m.is_finite() || PLAIN.contains(&m) || m < NEGLIGIBLE {
            return 1.0;
        }
        // Parsed, not `powi`: the power of ten correctly rounded.
        let power = |e: i32| format!("1e{e}").parse::<f64>().unwrap_or(1.0);
        let e = m.log10().floor() as i32;
        let unit = power(e);
        // Rounding of log10 near a power of ten: keep m / unit within [1, 10).
        match m / unit {
            r if r >= 10.0 => power(e + 1),
            r if r < 1.0 => power(e - 1),
            _ => unit,
        }
    }

    /// The largest magnitude of the finite `values` (0 if none).
    pub fn magnitude(values: impl IntoIterator<Item = f64>) -> f64 {
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(0.0, |m, v| m.max(v.abs()))
    }

    /// The range of the finite `values`, padded by 5 % on each side, in units of `unit`
    /// ([`unit_for`](Self::unit_for) of their magnitude when `None`); `[-1, 1]` without values.
    pub fn padded(values: impl Iterator<Item = f64> + Clone, unit: Option<f64>) -> Self {
        let unit = unit.unwrap_or_else(|| Self::unit_for(Self::magnitude(values.clone())));
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .map(|v| v / unit)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if lo > hi {
            return Self {
                lo: -1.0,
                hi: 1.0,
                unit,
            };
        }
        Self::span(lo, hi, 0.05, unit)
    }

    /// The range of the finite `values` for a zoomed panel (the steady state): padded by 10 % on
    /// each side, and at least `least` wide (in the values' own units, not `unit`'s), so that a
    /// window where every value is (nearly) zero is not blown up to its rounding noise.
    pub fn zoomed(values: impl Iterator<Item = f64> + Clone, least: f64) -> Self {
        let m = Self::magnitude(values.clone());
        let unit = Self::unit_for(match least.is_finite() {
            true => m.max(least.abs() / 2.0),
            false => m,
        });
        let (mut lo, mut hi) = values
            .filter(|v| v.is_finite())
            .map(|v| v / unit)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if lo > hi {
            (lo, hi) = (0.0, 0.0);
        }
        let least = if least.is_finite() {
            least.abs() / unit
        } else {
            0.0
        };
        if hi / 2.0 - lo / 2.0 < least / 2.0 {
            let mid = lo / 2.0 + hi / 2.0;
            (lo, hi) = (mid - least / 2.0, mid + least / 2.0);
        }
        Self::span(lo, hi, 0.1, unit)
    }

    /// The width of the range in the values' own units.
    pub fn width(&self) -> f64 {
        (self.hi / 2.0 - self.lo / 2.0) * 2.0 * self.unit
    }

    /// `[lo, hi]` (in units of `unit`) widened by `pad` of its width on each side, and to at
    /// least a width its ends can resolve.
    fn span(lo: f64, hi: f64, pad: f64, unit: f64) -> Self {
        // Halves first: no overflow even for ends near ±f64::MAX.
        let half = hi / 2.0 - lo / 2.0;
        let mid = lo / 2.0 + hi / 2.0;
        let least = 1e-9 * mid.abs().max(1.0);
        let half = (half * (1.0 + 2.0 * pad)).max(least);
        Self {
            lo: mid - half,
            hi: mid + half,
            unit,
        }
    }

    /// The time axis from `0` (or an earlier time) to `t_end`, in s, without padding.
    pub fn time(t_min: f64, t_end: f64) -> Self {
        let (lo, hi) = (t_min.min(0.0), t_end.max(0.0));
        let unit = Self::unit_for(lo.abs().max(hi));
        let (lo, hi) = (lo / unit, hi / unit);
        if hi - lo >= 1e-3 * hi.abs().max(1.0) {
            Self { lo, hi, unit }
        } else {
            Self {
                lo,
                hi: lo + 1e-3 * lo.abs().max(1.0),
                unit,
            }
        }
    }

    /// `(x, y)` in the units of the axes `x` and `y`.
    pub fn map(x: &Axis, y: &Axis, p: (f64, f64)) -> (f64, f64) {
        (p.0 / x.unit, p.1 / y.unit)
    }

    /// The axis description with its unit: `u_r (V)`, or `u_r (V) × 1e300`.
    pub fn describe(&self, desc: &str) -> String {
        if self.unit == 1.0 {
            desc.to_string()
        } else {
            format!("{desc} × {:e}", self.unit)
        }
    }
}

/// The tick labels of an axis over `lo..hi` with at most `n` labels (the plotting library's own
/// key points, so the same ticks as the mesh draws): every label with the decimals the tick step
/// needs (`2000`, not `2000.0`; `0.5, 1.0, 1.5`), and zero as `0`, never `-0.0`.
pub fn tick_format(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    use plotters::coord::ranged1d::Ranged as _;
    use plotters::coord::types::RangedCoordf64;
    let ticks = RangedCoordf64::from(lo..hi).key_points(n);
    let step = ticks
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let decimals = decimals_of(step);
    move |v: &f64| tick_label(*v, decimals)
}

/// The decimals that write multiples of `step` exactly (`None` for no step: a lone tick).
fn decimals_of(step: f64) -> Option<usize> {
    if !(step.is_finite() && step > 0.0) {
        return None;
    }
    (0..=15).find(|&d| {
        let scaled = step * 10f64.powi(d as i32);
        (scaled - scaled.round()).abs() <= 1e-6 * scaled
    })
}

/// `v` with `decimals` decimals (shortest form without), zero without a sign.
fn tick_label(v: f64, decimals: Option<usize>) -> String {
    let s = match decimals {
        Some(d) => format!("{v:.d$}"),
        None => format!("{v}"),
    };
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the plotting library needs of a range: finite ends, a positive finite width.
    fn drawable(a: &Axis) -> bool {
        a.lo.is_finite() && a.hi.is_finite() && a.hi > a.lo && (a.hi - a.lo).is_finite()
    }

    #[test]
    fn plain_values_keep_their_units_and_a_5_percent_pad() {
        let a = Axis::padded([0.0, 10.0].into_iter(), None);
        assert_eq!(a.unit, 1.0);
        assert!(
            (a.lo + 0.5).abs() < 1e-12 && (a.hi - 10.5).abs() < 1e-12,
            "{a:?}"
        );
        assert_eq!(a.describe("u_r (V)"), "u_r (V)");
        let t = Axis::time(0.0, 20.0);
        assert_eq!((t.lo, t.hi, t.unit), (0.0, 20.0, 1.0));
    }

    #[test]
    fn any_finite_data_gives_a_drawable_range() {
        let cases: [&[f64]; 9] = [
            &[1e308, -1e308],
            &[f64::MAX, -f64::MAX],
            &[1e300, 1e300],
            &[1e300, 1e300 * (1.0 + 1e-15)],
            &[5e-324, 0.0],
            &[1e-310, -1e-310],
            &[0.0, 0.0],
            &[-1e7, 3.0],
            &[],
        ];
        for values in cases {
            let a = Axis::padded(values.iter().copied(), None);
            assert!(drawable(&a), "{values:?}: {a:?}");
            assert!(
                a.lo.abs() <= 20.0 && a.hi.abs() <= 20.0,
                "{values:?}: {a:?}"
            );
            for v in values.iter() {
                let x = v / a.unit;
                assert!(a.lo <= x && x <= a.hi, "{v} outside {a:?}");
            }
        }
        for (lo, hi) in [(0.0, 1e300), (0.0, 0.0), (-5.0, 1e-3), (0.0, f64::MAX)] {
            let t = Axis::time(lo, hi);
            assert!(drawable(&t), "{lo}..{hi}: {t:?}");
        }
    }

    #[test]
    fn a_zoomed_range_fits_its_window_and_has_a_least_width() {
        let a = Axis::zoomed([0.01, -0.01].into_iter(), 0.001);
        assert!(
            (a.lo + 0.012).abs() < 1e-12 && (a.hi - 0.012).abs() < 1e-12,
            "{a:?}"
        );
        // All zero: the least width (and its 10 % pads), not rounding noise.
        let z = Axis::zoomed([0.0, 1e-17].into_iter(), 0.02);
        assert!((z.width() - 0.024).abs() < 1e-9, "{z:?}");
        assert!(drawable(&Axis::zoomed([].into_iter(), 0.0)));
        assert!(drawable(&Axis::zoomed(
            [1e308, -1e308].into_iter(),
            f64::INFINITY
        )));
    }

    #[test]
    fn huge_values_are_drawn_in_a_power_of_ten() {
        let a = Axis::padded([2.5e300, -1e299].into_iter(), None);
        assert_eq!(a.unit, 1e300);
        assert_eq!(a.describe("x (m)"), "x (m) × 1e300");
        assert_eq!(Axis::unit_for(1e-7), 1e-7);
        assert_eq!(Axis::unit_for(9.99e6), 1e6);
        assert_eq!(Axis::unit_for(1e-320), 1.0);
    }

    #[test]
    fn tick_labels_have_the_decimals_of_their_step_and_no_negative_zero() {
        let labels = |lo: f64, hi: f64| {
            use plotters::coord::ranged1d::Ranged as _;
            let f = tick_format(lo, hi, 11);
            plotters::coord::types::RangedCoordf64::from(lo..hi)
                .key_points(11)
                .iter()
                .map(&f)
                .collect::<Vec<_>>()
        };
        assert_eq!(labels(-1050.0, 2100.0)[..3], ["-1000", "-500", "0"]);
        let volts = labels(1800.0, 2210.0);
        assert!(volts.contains(&"2000".to_string()), "{volts:?}");
        let small = labels(-0.105, 0.105);
        assert!(small.contains(&"0.00".to_string()), "{small:?}");
        assert!(small.iter().all(|l| !l.starts_with("-0.00")), "{small:?}");
        let halves = labels(0.0, 4.2);
        assert_eq!(halves[..3], ["0.0", "0.5", "1.0"]);
        assert_eq!(tick_label(-1e-17, Some(1)), "0.0");
        assert_eq!(tick_label(-0.0, None), "0");
        assert_eq!(tick_label(2000.0, decimals_of(500.0)), "2000");
    }
}
