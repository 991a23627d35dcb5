//! The implementation against the check values of docs/model.md §8, the first ticks of both
//! paper runs, the paper's derivatives (6) and (7), and the error bounds of the paper's runs.

use formation_tests::{parse_trajectory, reference_rows, scaled_diff, wrap, TrajectoryRow};

fn row(rows: &[TrajectoryRow], tick: u64, robot: u32) -> &TrajectoryRow {
    rows.iter()
        .find(|r| r.tick == tick && r.robot == robot)
        .unwrap_or_else(|| panic!("no row for tick {tick}, robot {robot}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn spec_section_8_check_values() {
    let rows = reference_rows("wedge-s-curve", Some(5.0));
    let cases = [
        (0, 0, 577.212850573, 63.9185109061),
        (0, 1, 271.109669398, 200.525633704),
        (0, 2, -10.6835732228, -171.245811879),
        (1, 1, 254.447677533, 260.784426032),
    ];
    for (tick, robot, u_r, u_l) in cases {
        let r = row(&rows, tick, robot);
        assert!(
            rel(r.u[0], u_r) < 1e-6,
            "tick {tick} robot {robot}: u_r {} vs {u_r}",
            r.u[0]
        );
        assert!(
            rel(r.u[1], u_l) < 1e-6,
            "tick {tick} robot {robot}: u_l {} vs {u_l}",
            r.u[1]
        );
    }
    let f = row(&rows, 5000, 1)
        .formation
        .expect("robot 1 is a follower");
    assert!(
        rel(f.separation, 1.71391e-5) < 1e-5,
        "sep_err {}",
        f.separation
    );
    assert!(
        rel(f.bearing, -1.24604e-4) < 1e-5,
        "bearing_err {}",
        f.bearing
    );
}

/// The first 21 ticks of both runs against the check vectors of tests/data (12 significant digits).
#[test]
fn first_ticks_match_spec_vectors() {
    for (name, file) in [
        (
            "wedge-s-curve",
            include_str!("../../data/wedge-s-curve-ticks-0-20.csv"),
        ),
        (
            "wedge-right-angle",
            include_str!("../../data/wedge-right-angle-ticks-0-20.csv"),
        ),
    ] {
        let want = parse_trajectory(file).expect("vectors parse");
        let got = reference_rows(name, Some(0.1));
        assert_eq!(want.len(), 63);
        for w in &want {
            let g = row(&got, w.tick, w.robot);
            let pairs = [
                ("x", g.state.x, w.state.x),
                ("y", g.state.y, w.state.y),
                ("theta", g.state.theta, w.state.theta),
                ("v", g.state.v, w.state.v),
                ("omega", g.state.w, w.state.w),
                ("u_r", g.u[0], w.u[0]),
                ("u_l", g.u[1], w.u[1]),
                ("e1", g.e.unwrap()[0], w.e.unwrap()[0]),
                ("e2", g.e.unwrap()[1], w.e.unwrap()[1]),
                ("e3", g.e.unwrap()[2], w.e.unwrap()[2]),
            ];
            for (col, a, b) in pairs {
                assert!(
                    scaled_diff(a, b) < 1e-9,
                    "{name} tick {} robot {} {col}: {a} vs {b}",
                    w.tick,
                    w.robot
                );
            }
            assert_eq!(g.formation.is_some(), w.formation.is_some());
            if let (Some(a), Some(b)) = (g.formation, w.formation) {
                assert!(scaled_diff(a.separation, b.separation) < 1e-9);
                assert!(scaled_diff(a.bearing, b.bearing) < 1e-9);
            }
        }
    }
}

/// Separation, bearing and heading of follower `j` to leader 0, and what eq. (6)/(7) need.
struct Pair<'a> {
    f: &'a TrajectoryRow,
    l: &'a TrajectoryRow,
    l_d: f64,
    psi_d: f64,
}

impl Pair<'_> {
    fn separation(&self) -> f64 {
        self.l_d - self.f.formation.unwrap().separation
    }
    fn bearing(&self) -> f64 {
        wrap(self.psi_d - self.f.formation.unwrap().bearing)
    }
    fn theta_ij(&self) -> f64 {
        self.l.state.theta - self.f.state.theta
    }
}

const D: f64 = 0.25;

/// Ticks where the motion is smooth enough for a central difference: after the start transient
/// (the voltages change by volts per tick before about 1.5 s) and away from the turn-rate
/// reversal at 10 s, where the difference is only good to about 1e-3.
fn smooth_ticks() -> impl Iterator<Item = u64> {
    (1_500..9_900).chain(10_500..12_000).step_by(7)
}
const H: f64 = 0.001;

/// Median and largest of a set of differences.
#[derive(Debug)]
struct Spread {
    median: f64,
    max: f64,
}

impl Spread {
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        Self {
            median: v[v.len() / 2],
            max: v[v.len() - 1],
        }
    }

    fn assert_within(&self, median: f64, max: f64, what: &str) {
        assert!(
            self.median < median && self.max < max,
            "{what}: median {} (want < {median}), max {} (want < {max})",
            self.median,
            self.max
        );
    }
}

/// Finite differences of `l_ij` and `psi_ij` along the s-curve run match eq. (6).
#[test]
fn sensor_model_obeys_equation_6() {
    let rows = reference_rows("wedge-s-curve", Some(12.0));
    for (j, psi_d) in [(1u32, 120f64.to_radians()), (2, -120f64.to_radians())] {
        let pair = |k: u64| Pair {
            f: row(&rows, k, j),
            l: row(&rows, k, 0),
            l_d: 2.0,
            psi_d,
        };
        let (mut dl, mut dpsi) = (Vec::new(), Vec::new());
        for k in smooth_ticks() {
            let (prev, now, next) = (pair(k - 1), pair(k + 1), pair(k));
            let p = next;
            let (vi, wi) = (p.l.state.v, p.l.state.w);
            let (vj, wj) = (p.f.state.v, p.f.state.w);
            let (l, psi) = (p.separation(), p.bearing());
            let gamma = psi + p.theta_ij();
            let l_dot = vj * gamma.cos() - vi * psi.cos() + D * wj * gamma.sin();
            let psi_dot = (vi * psi.sin() - vj * gamma.sin() + D * wj * gamma.cos() - l * wi) / l;
            let fd_l = (now.separation() - prev.separation()) / (2.0 * H);
            let fd_psi = wrap(now.bearing() - prev.bearing()) / (2.0 * H);
            dl.push(scaled_diff(fd_l, l_dot));
            dpsi.push(scaled_diff(fd_psi, psi_dot));
        }
        let (dl, dpsi) = (Spread::of(dl), Spread::of(dpsi));
        eprintln!("robot {j}: l' {dl:?}, psi' {dpsi:?}");
        // A central difference is O(h^2): typically 1e-9 here, up to a few 1e-4 on the kinks of
        // the zero-order-held voltages at the load change and under the disturbance. A wrong
        // sensor model (say, the bearing of the axle midpoint instead of the front point) is off
        // by O(d w / v) ~ 1e-1.
        dl.assert_within(1e-7, 1e-3, "l_ij' against eq. (6)");
        dpsi.assert_within(1e-7, 1e-3, "psi_ij' against eq. (6)");
    }
}

/// Finite differences of the follower errors `e1, e2, e3` match eq. (7).
#[test]
fn follower_errors_obey_equation_7() {
    let rows = reference_rows("wedge-s-curve", Some(12.0));
    let (k2, l_d) = (5.0, 2.0);
    for (j, psi_d) in [(1u32, 120f64.to_radians()), (2, -120f64.to_radians())] {
        let mut diffs = [Vec::new(), Vec::new(), Vec::new()];
        for k in smooth_ticks() {
            let (f, l) = (row(&rows, k, j), row(&rows, k, 0));
            let (fp, fnx) = (row(&rows, k - 1, j), row(&rows, k + 1, j));
            let (vi, wi, vj, wj) = (l.state.v, l.state.w, f.state.v, f.state.w);
            let theta_ij = l.state.theta - f.state.theta;
            let gamma_d = psi_d + theta_ij;
            let [e1, e2, e3] = f.e.unwrap();
            let theta_jr = f.state.theta + e3;
            let theta_jr_dot =
                (wi * l_d * gamma_d.cos() + vi * wrap(l.state.theta - theta_jr).sin() + k2 * e2)
                    / D;
            let e_dot = [
                -vj + vi * theta_ij.cos() + wj * e2 - wi * l_d * gamma_d.sin(),
                -wj * e1 + vi * theta_ij.sin() - D * wj + wi * l_d * gamma_d.cos(),
                theta_jr_dot - wj,
            ];
            let fd = [
                (fnx.e.unwrap()[0] - fp.e.unwrap()[0]) / (2.0 * H),
                (fnx.e.unwrap()[1] - fp.e.unwrap()[1]) / (2.0 * H),
                wrap(fnx.e.unwrap()[2] - fp.e.unwrap()[2]) / (2.0 * H),
            ];
            for i in 0..3 {
                diffs[i].push(scaled_diff(fd[i], e_dot[i]));
            }
        }
        let [d1, d2, d3] = diffs.map(Spread::of);
        eprintln!("robot {j}: e1' {d1:?}, e2' {d2:?}, e3' {d3:?}");
        d1.assert_within(1e-7, 1e-3, "e1' against eq. (7)");
        d2.assert_within(1e-7, 1e-3, "e2' against eq. (7)");
        // theta_jr advances by explicit Euler (docs/model.md §4), so on the kinks e3's central
        // difference is only O(h) accurate; the median stays tight.
        d3.assert_within(1e-6, 5e-2, "e3' against eq. (7)");
    }
}

#[test]
fn s_curve_formation_holds_between_2_and_10_s() {
    let rows = reference_rows("wedge-s-curve", Some(10.0));
    for r in rows.iter().filter(|r| r.t >= 2.0 && r.t <= 10.0) {
        match r.formation {
            Some(f) => {
                assert!(
                    f.separation.abs() < 0.01,
                    "t = {} robot {}: sep_err {}",
                    r.t,
                    r.robot,
                    f.separation
                );
                assert!(
                    f.bearing.abs() < 0.01,
                    "t = {} robot {}: bearing_err {}",
                    r.t,
                    r.robot,
                    f.bearing
                );
            }
            None => {
                let pos = r.e.unwrap()[0].hypot(r.e.unwrap()[1]);
                assert!(pos < 0.02, "t = {} leader position error {pos}", r.t);
            }
        }
    }
}

#[test]
fn right_angle_errors_are_small_at_10_s() {
    let rows = reference_rows("wedge-right-angle", None);
    let last: Vec<_> = rows.iter().filter(|r| r.tick == 10_000).collect();
    assert_eq!(last.len(), 3);
    for r in last {
        let mut errors = r.e.unwrap().to_vec();
        if let Some(f) = r.formation {
            errors.extend([f.separation, f.bearing]);
        }
        for e in errors {
            assert!(e.abs() < 1e-3, "robot {}: error {e} at t = 10 s", r.robot);
        }
    }
}
