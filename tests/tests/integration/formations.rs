//! N-robot formations and a changing membership: generated formations are exact in the
//! co-simulation, the wedge holds, and followers join and leave a running simulation.

use std::time::{Duration, Instant};

use formation_tests::{
    bus_leftovers, children_of, lines_of, orchestrator, parse_membership, reference_rows_of,
    wait_until, Conformance, MembershipEvent, Run, RunData, TrajectoryRow, DEFAULT_STALL,
};

/// A generated 16-robot formation of `shape`: `spawn` writes `simulate`'s files, byte for byte.
fn spawn_equals_simulate_16(shape: &str) {
    let runs = Conformance::new(&format!("n16-{shape}"))
        .check(|run| run.robots(16).formation(shape).duration(3.0));
    let lines = runs.reference.file("trajectory.csv").lines().count();
    assert_eq!(lines, 1 + 16 * 3001, "a header and every tick of the run");
}

#[test]
fn column_of_16_is_exact_in_the_co_simulation() {
    spawn_equals_simulate_16("column");
}

#[test]
fn tree_of_16_is_exact_in_the_co_simulation() {
    spawn_equals_simulate_16("tree");
}

#[test]
fn wedge_of_16_is_exact_in_the_co_simulation() {
    spawn_equals_simulate_16("wedge");
}

/// A 9-robot wedge (4 per arm, spacing 2 m) on the s-curve: every follower within 1 cm of its
/// separation from 3 s (a measured run settles them all by 2.2 s, the outermost last) until the
/// turn-rate reversal at 10 s.
#[test]
fn nine_robot_wedge_holds_within_1_cm_between_3_and_10_s() {
    let rows = reference_rows_of(&["--robots", "9", "--formation", "wedge", "--duration", "10"]);
    let mut worst = 0.0f64;
    for r in rows.iter().filter(|r| r.t >= 3.0 && r.t <= 10.0) {
        if let Some(f) = r.formation {
            worst = worst.max(f.separation.abs());
            assert!(
                f.separation.abs() < 0.01,
                "t = {} robot {}: sep_err {}",
                r.t,
                r.robot,
                f.separation
            );
        }
    }
    assert!(worst > 0.0);
}

fn rows_of(rows: &[TrajectoryRow], robot: u32) -> Vec<&TrajectoryRow> {
    rows.iter().filter(|r| r.robot == robot).collect()
}

#[test]
fn a_follower_joins_a_paced_run_and_takes_its_place() {
    // Paced: simulated time can only lag the wall clock times the pace, never lead it, however
    // loaded the machine; that bounds the join tick below.
    let (pace, duration) = (2.0, 12.0);
    let started = Instant::now();
    let mut bg = Run::spawn("join")
        .robots(3)
        .duration(duration)
        .realtime(pace)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    // At about t = 2 s of simulated time (the formation settled), however long that takes.
    bg.wait_for_tick(2000, DEFAULT_STALL);
    let add = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "2",
        "--bearing",
        "-120",
    ]);
    assert!(add.success());
    // The latest tick the join can be at: the ticks the pace allowed by the answer.
    let latest = (started.elapsed().as_secs_f64() * pace / 0.001).ceil() as u64;
    let said = &add.stdout;
    assert!(
        said.contains("robot 3 (pid") && said.contains("joined at tick"),
        "{said}"
    );
    let out = bg.wait(Duration::from_secs(60));

    let rows = out.rows();
    let joiner = rows_of(&rows, 3);
    let join_tick = joiner[0].tick;
    assert!(
        said.contains(&format!("joined at tick {join_tick}")),
        "{said}"
    );
    assert!(
        (1..=latest).contains(&join_tick),
        "joined at tick {join_tick}, after the tick the pace allowed by the answer, {latest}"
    );
    let last_tick = (duration / 0.001) as u64;
    assert_eq!(
        joiner.len() as u64,
        last_tick + 1 - join_tick,
        "a row every tick from the join on"
    );
    let settled = joiner
        .iter()
        .find(|r| r.formation.unwrap().separation.abs() < 0.01)
        .expect("the joiner settles");
    assert!(
        settled.t - joiner[0].t < 3.0,
        "took {} s",
        settled.t - joiner[0].t
    );

    let summary: serde_json::Value = serde_json::from_str(&out.file("summary.json")).unwrap();
    let r3 = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["id"] == 3)
        .unwrap();
    assert_eq!(r3["first_tick"], join_tick);

    // The others are untouched by its arrival: same lines as a run without it.
    let alone = Run::simulate("join/alone").duration(duration).run();
    let (with, without) = (out.file("trajectory.csv"), alone.file("trajectory.csv"));
    assert!(lines_of(&with, &[0, 1, 2]) == lines_of(&without, &[0, 1, 2]));
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn removing_a_leaf_and_refusing_or_reassigning_a_leader() {
    let mut bg = Run::spawn("remove")
        .robots(4)
        .formation("column")
        .duration(10.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    // At t = 2 s of simulated time: the column has settled before robot 1 leaves.
    bg.wait_for_tick(2000, DEFAULT_STALL);
    let refused = orchestrator(&["remove", "--sim", &sim, "--robot", "1"]);
    assert_eq!(refused.code(), Some(2));
    let err = &refused.stderr;
    assert!(
        err.contains("robot 1 leads robot(s) 2: refused; add --reassign"),
        "{err}"
    );
    let leaf = orchestrator(&["remove", "--sim", &sim, "--robot", "3"]);
    assert!(leaf.success());
    let unknown = orchestrator(&["remove", "--sim", &sim, "--robot", "3"]);
    assert_eq!(unknown.code(), Some(2), "robot 3 is gone");
    let reassign = orchestrator(&["remove", "--sim", &sim, "--robot", "1", "--reassign"]);
    assert!(reassign.success());
    let out = bg.wait(Duration::from_secs(60));
    let log = &out.stderr;
    assert!(log.contains("robot 2 follows robot 0 from tick"), "{log}");

    let rows = out.rows();
    let (r1, r2, r3) = (rows_of(&rows, 1), rows_of(&rows, 2), rows_of(&rows, 3));
    assert!(
        r3.last().unwrap().tick < r1.last().unwrap().tick,
        "the leaf left first"
    );
    assert!(r1.last().unwrap().tick < 10_000 && r2.last().unwrap().tick == 10_000);
    // The orphan converges to its new slot behind robot 0 within 3 s.
    let left = r1.last().unwrap().t;
    for r in r2.iter().filter(|r| r.t > left + 3.0) {
        let f = r.formation.unwrap();
        assert!(
            f.separation.abs() < 0.01 && f.bearing.abs() < 0.01,
            "t = {}: {f:?}",
            r.t
        );
    }
    let summary: serde_json::Value = serde_json::from_str(&out.file("summary.json")).unwrap();
    let s1 = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["id"] == 1)
        .unwrap();
    assert_eq!(s1["last_tick"], r1.last().unwrap().tick);

    // membership.csv: both removals at the tick after each robot's last row, and the
    // reassignment with the new leader and the old slot; plot names the new leader too.
    let members = parse_membership(&out.file("membership.csv")).unwrap();
    let events: Vec<_> = members
        .iter()
        .map(|m| (m.robot, m.event, m.slot.map(|s| s.leader)))
        .collect();
    assert_eq!(
        events,
        [
            (3, MembershipEvent::Left, None),
            (2, MembershipEvent::Relinked, Some(0)),
            (1, MembershipEvent::Left, None),
        ],
        "{members:?}"
    );
    assert_eq!(members[0].tick, r3.last().unwrap().tick + 1);
    assert_eq!(members[2].tick, r1.last().unwrap().tick + 1);
    let slot = members[1].slot.unwrap();
    assert_eq!(slot.separation, 2.0);
    assert!(
        (slot.bearing.abs() - std::f64::consts::PI).abs() < 1e-12,
        "{slot:?}"
    );
    let data = RunData::read(&out.path("")).unwrap();
    let label = data.robots.iter().find(|r| r.id == 2).unwrap().label();
    assert_eq!(label, "robot 2 (follower of 1, then 0)");
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn a_joiner_killed_in_its_handshake_leaves_the_run_going() {
    // The joiner sleeps (in slices) far longer than the test takes to kill it, so the kill
    // lands in its handshake however loaded the machine; the run, 5 s of wall time once going,
    // outlasts both.
    let mut bg = Run::spawn("join-kill")
        .robots(3)
        .duration(10.0)
        .realtime(2.0)
        .wait("block")
        .env("FORMATION_JOIN_DELAY_MS", "600000")
        .start();
    // The run is going: add-follower finds its services.
    bg.wait_for_tick(1, DEFAULT_STALL);
    let sim = bg.sim().to_string();
    let adder =
        std::thread::spawn(move || orchestrator(&["add-follower", "--sim", &sim, "--leader", "0"]));
    // The joiner: the agent started with --leader.
    let joiner = wait_until(
        "the joiner (an agent started with --leader)",
        Duration::from_secs(10),
        || {
            children_of(bg.pid()).into_iter().map(|(p, _)| p).find(|p| {
                std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                    .is_ok_and(|c| c.contains("--leader"))
            })
        },
    );
    unsafe {
        libc::kill(joiner as i32, libc::SIGKILL);
    }
    let add = adder.join().unwrap();
    assert_eq!(add.code(), Some(1));
    assert!(add.stderr.contains("robot 3 did not join"));
    // The run goes on to its end (and fails the test unless it exits 0).
    let out = bg.wait(Duration::from_secs(60));
    let log = &out.stderr;
    assert!(log.contains(&format!("robot 3 (pid {joiner}) was killed by signal 9 (SIGKILL) during its handshake; dropped, the run goes on")), "{log}");
    let rows = out.rows();
    assert_eq!(rows.len(), 3 * 10001);
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}

/// Issue 15: `add-follower --pose 1e10,0,0` once printed "joined", exited 0, and the run then
/// stopped on a numerical fault. A join is checked as a robot of the scenario is (the same
/// function, the same sanity bounds) before anything starts: refused (exit 2) naming the rule,
/// and the run goes on to its end untouched.
#[test]
fn a_join_out_of_bounds_is_refused_and_the_run_goes_on() {
    let mut bg = Run::spawn("join-refused")
        .robots(3)
        .duration(8.0)
        .realtime(2.0)
        .wait("block")
        .start();
    bg.wait_for_children();
    let sim = bg.sim().to_string();
    for (flags, why) in [
        (
            &["--leader", "0", "--pose", "1e10,0,0"][..],
            "error: the new follower's pose: (10000000000, 0) is 1e10 m from the origin, beyond the sanity bound of 1e9 m (plant.sanity.max_distance)",
        ),
        (
            &["--leader", "0", "--separation", "nan"],
            "error: the new follower's separation: must be a finite number (got NaN)",
        ),
        (
            &["--leader", "1", "--separation=-2"],
            "error: the new follower's separation: must be in (0, 1e9] m",
        ),
        (
            &["--leader", "2", "--bearing", "1e300"],
            "error: the new follower's bearing_deg: must be within ±36000 deg, 100 turns (got 1e300)",
        ),
        (
            &["--leader", "9"],
            "error: leader 9 is not a robot of this simulation (active: 0, 1, 2)",
        ),
    ] {
        let mut args = vec!["add-follower", "--sim", &sim];
        args.extend(flags);
        let out = orchestrator(&args);
        assert_eq!(out.code(), Some(2), "{flags:?}: {}", out.stderr);
        assert!(out.stderr.contains(why), "{flags:?}: {}", out.stderr);
    }
    // The run ends as it would have without the requests (and fails the test unless it exits 0).
    let out = bg.wait(Duration::from_secs(60));
    assert!(!out.stderr.contains("numerical fault"), "{}", out.stderr);
    assert_eq!(out.rows().len(), 3 * 8001, "no robot joined");
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}
