//! The trail follower law for long chains (issue 16): generated formations with `--law trail`
//! hold their slots along the root's path on the s-curve, with no growth along the chain, under
//! a delayed link, and the 64-robot column is exact in the co-simulation.
//!
//! The slot error is the distance of a robot's axle to its slot, `hypot(e1, e2)` of its
//! trajectory row (the trail law logs its slot errors as `e1, e2, e3`). Windows start at
//! 3 s and include the turn-rate reversal (it reaches robot k later, inside every window).

use std::collections::BTreeMap;
use std::time::Duration;

use formation_tests::{exclusive, reference_rows_of, Conformance, Run, TrajectoryRow};

/// Where every measured window starts, in s.
const FROM: f64 = 3.0;

/// Per robot: the peak slot error and the peak `|sep_err|` for `t >= FROM`.
fn peaks(rows: &[TrajectoryRow]) -> BTreeMap<u32, (f64, f64)> {
    let mut out: BTreeMap<u32, (f64, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.t >= FROM) {
        let p = out.entry(r.robot).or_default();
        let e =
            r.e.expect("the trail law and the leader law log their errors");
        p.0 = p.0.max(e[0].hypot(e[1]));
        if let Some(f) = r.formation {
            p.1 = p.1.max(f.separation.abs());
        }
    }
    out
}

fn trail_rows(flags: &[&str]) -> Vec<TrajectoryRow> {
    let mut all = vec!["--law", "trail"];
    all.extend_from_slice(flags);
    reference_rows_of(&all)
}

/// The done-when of issue 16 for the 16-robot column at L = 2 m: slot errors under 5 cm and
/// `|sep_err|` under 1 cm from 3 s on, and each robot's peak at most 1.1 times its leader's.
/// Measured: slot errors 1.43-1.45 cm (the root's own tracking error at the reversal, 1.43 cm,
/// repeated down the chain), `|sep_err|` at most 4.0 mm, peak ratios 0.99-1.01.
#[test]
fn column_of_16_holds_its_slots_with_no_growth_along_the_chain() {
    let rows = trail_rows(&["--robots", "16", "--formation", "column"]);
    let p = peaks(&rows);
    assert_eq!(p.len(), 16);
    for (&robot, &(slot, sep)) in p.iter().filter(|(r, _)| **r > 0) {
        assert!(slot < 0.05, "robot {robot}: slot error {slot} m");
        assert!(sep < 0.01, "robot {robot}: |sep_err| {sep} m");
        let leader = p[&(robot - 1)].0;
        assert!(
            slot <= 1.1 * leader,
            "robot {robot}: peak slot error {slot} m, its leader's {leader} m"
        );
    }
}

/// The generator's 32-robot tree at L = 2 m: every follower within 5 cm of its slot from 3 s
/// on, the outermost lanes (8.7 m beside the root's path) included. Measured: at most 2.7 cm.
#[test]
fn tree_of_32_holds_its_slots() {
    let rows = trail_rows(&["--robots", "32", "--formation", "tree"]);
    let p = peaks(&rows);
    assert_eq!(p.len(), 32);
    for (&robot, &(slot, _)) in p.iter().filter(|(r, _)| **r > 0) {
        assert!(slot < 0.05, "robot {robot}: slot error {slot} m");
    }
}

/// A 20-tick delay on every link: the trail column's errors at most 1.5 times those without.
/// The relay adds a tick per hop besides, so robot 15 acts on a sample 314 ticks old; the law
/// extrapolates the root's arc length from the sample's tick. Measured: equal to 1e-5 m.
#[test]
fn a_20_tick_link_delay_leaves_the_column_errors_within_1_5_times() {
    let column = ["--robots", "16", "--formation", "column"];
    let base = peaks(&trail_rows(&column));
    let mut delayed_flags = column.to_vec();
    delayed_flags.extend(["--link-delay", "20"]);
    let delayed = peaks(&trail_rows(&delayed_flags));
    for (robot, &(slot, sep)) in delayed.iter().filter(|(r, _)| **r > 0) {
        let (slot0, sep0) = base[robot];
        assert!(
            slot <= 1.5 * slot0,
            "robot {robot}: slot error {slot} m delayed, {slot0} m not"
        );
        assert!(
            sep <= 1.5 * sep0,
            "robot {robot}: |sep_err| {sep} m delayed, {sep0} m not"
        );
    }
}

/// The paper's law is untouched by `--law`: `--law paper` is the default, row for row.
#[test]
fn law_paper_is_the_default() {
    let flags = ["--robots", "4", "--formation", "column", "--duration", "1"];
    let mut paper = flags.to_vec();
    paper.extend(["--law", "paper"]);
    assert_eq!(reference_rows_of(&flags), reference_rows_of(&paper));
}

/// A stalled leader makes its trail follower warn in `warnings.csv`, once where it begins and
/// once where it ends, and the follower keeps its law (its row still has its slot errors).
/// Robot 1 starts 6 m behind its slot (robot 2 senses it 2 m too far), catches up, and the
/// warning ends.
#[test]
fn a_leader_far_from_its_slot_is_a_warning_event() {
    let dir = formation_tests::scratch_dir("trail/warning");
    let scenario = dir.join("column.toml");
    let base = formation_tests::resolve_flags(
        "simulate",
        &[
            "--robots",
            "3",
            "--formation",
            "column",
            "--law",
            "trail",
            "--duration",
            "4",
        ],
    )
    .unwrap()
    .unwrap();
    let mut s = base.clone();
    s.robots[1].pose.x -= 6.0;
    std::fs::write(&scenario, s.to_toml()).unwrap();
    let done = Run::simulate("trail/warning-run").scenario(&scenario).run();
    let events = done.file("warnings.csv");
    let lines: Vec<&str> = events.lines().collect();
    assert_eq!(lines[0], "tick,t,robot,leader,warning,separation_m");
    let of_robot_2: Vec<Vec<&str>> = lines[1..]
        .iter()
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[2] == "2")
        .collect();
    // Robot 1 overshoots its slot while it catches up: robot 2 warns twice (too far, then too
    // near), each warning a beginning and an end.
    assert!(
        of_robot_2.len() >= 2 && of_robot_2.len().is_multiple_of(2),
        "beginnings and ends:\n{events}"
    );
    for (i, f) in of_robot_2.iter().enumerate() {
        let want = ["separation-mismatch", "separation-mismatch-end"][i % 2];
        assert_eq!(f[4], want, "{events}");
    }
    // Robot 2 hears its first sample at tick 1 (one hop through robot 1).
    let begin = &of_robot_2[0];
    assert_eq!(&begin[..5], ["1", "0.001", "2", "1", "separation-mismatch"]);
    let sensed: f64 = begin[5].parse().unwrap();
    assert!((sensed - 2.0).abs() > 0.5, "{events}");
    let t_end: f64 = of_robot_2.last().unwrap()[1].parse().unwrap();
    assert!(t_end > 0.01 && t_end < 4.0, "{events}");
    // The follower kept its law: its slot errors are logged at every tick.
    let rows = formation_tests::read_rows(&done.path("trajectory.csv"));
    assert!(rows.iter().filter(|r| r.robot == 2).all(|r| r.e.is_some()));
}

/// The 64-robot trail column through `spawn` (65 processes) equals `simulate` byte for byte.
/// Taken alone (`exclusive`): on two cores a tick of 64 agents takes a few ms. The run's own
/// deadlines bound it: every agent's hello within the startup timeout, every command within
/// the tick timeout; the test's deadline is their sum over the run's ticks at the measured
/// pace, with a wide margin.
#[test]
fn column_of_64_is_exact_in_the_co_simulation() {
    let _alone = exclusive();
    let duration = 2.0;
    let n64 = |run: Run| {
        run.robots(64)
            .formation("column")
            .arg("--law", "trail")
            .duration(duration)
    };
    let (startup, tick) = (60.0, 10.0);
    // 2001 ticks at well under 50 ms each on a loaded machine (measured: 6 ms), after the
    // startup.
    let ticks = 2001.0;
    let limit = Duration::from_secs_f64(startup + tick + ticks * 0.05 + 60.0);
    let runs = Conformance::new("trail/n64")
        .within(limit)
        .spawn_with(move |run| run.startup_timeout(startup).tick_timeout(tick))
        .check(n64);
    let lines = runs.reference.file("trajectory.csv").lines().count();
    assert_eq!(lines, 1 + 64 * 2001, "a header and every tick of the run");
}
