//! N-robot formations and a changing membership: generated formations are exact in the
//! co-simulation, the wedge holds, and followers join and leave a running simulation.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use formation_tests::{
    bin, bus_leftovers, children_of, orchestrator, read, read_rows, reference_rows_of, run,
    scratch_dir, sim_name, wait_until, Background,
};
use plant::log::TrajectoryRow;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn spawn_equals_simulate_16(shape: &str) {
    let test = format!("n16-{shape}");
    let dir = scratch_dir(&test);
    let sim = sim_name(&test);
    let common = ["--robots", "16", "--formation", shape, "--duration", "3"];
    let (sim_out, spawn_out) = (dir.join("simulate"), dir.join("spawn"));
    let mut a = vec!["simulate", "--out", s(&sim_out)];
    a.extend(common);
    assert!(orchestrator(&a).status.success());
    let mut b = vec!["spawn", "--sim", &sim, "--out", s(&spawn_out)];
    b.extend(common);
    assert!(orchestrator(&b).status.success());
    let (x, y) = (
        read(&dir.join("simulate/trajectory.csv")),
        read(&dir.join("spawn/trajectory.csv")),
    );
    assert_eq!(x.lines().count(), 1 + 16 * 3001);
    assert!(
        x == y,
        "{shape}: spawn's trajectory.csv differs from simulate's"
    );
    assert_eq!(
        read(&dir.join("simulate/scenario.toml")),
        read(&dir.join("spawn/scenario.toml"))
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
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

/// The CSV lines of the robots in `ids`.
fn lines_of(csv: &str, ids: &[u32]) -> Vec<String> {
    csv.lines()
        .skip(1)
        .filter(|l| {
            let robot: u32 = l.split(',').nth(2).unwrap().parse().unwrap();
            ids.contains(&robot)
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn a_follower_joins_a_paced_run_and_takes_its_place() {
    let dir = scratch_dir("join");
    let sim = sim_name("join");
    let mut bg = Background::start(
        &dir,
        &[
            "spawn",
            "--robots",
            "3",
            "--duration",
            "8",
            "--realtime",
            "2",
            "--wait",
            "block",
            "--sim",
            &sim,
            "--out",
            s(&dir.join("out")),
        ],
    );
    // About t = 2 s of simulated time: 1 s of wall time at twice real time.
    std::thread::sleep(Duration::from_millis(1000));
    let add = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "2",
        "--bearing",
        "-120",
    ]);
    assert!(add.status.success());
    let said = String::from_utf8_lossy(&add.stdout);
    assert!(
        said.contains("robot 3 (pid") && said.contains("joined at tick"),
        "{said}"
    );
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.status.success());

    let rows = read_rows(&dir.join("out/trajectory.csv"));
    let joiner = rows_of(&rows, 3);
    let join_tick = joiner[0].tick;
    assert!(
        said.contains(&format!("joined at tick {join_tick}")),
        "{said}"
    );
    assert!(
        (1000..6000).contains(&join_tick),
        "joined at tick {join_tick}"
    );
    assert_eq!(
        joiner.len() as u64,
        8001 - join_tick,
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

    let summary: serde_json::Value =
        serde_json::from_str(&read(&dir.join("out/summary.json"))).unwrap();
    let r3 = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["id"] == 3)
        .unwrap();
    assert_eq!(r3["first_tick"], join_tick);

    // The others are untouched by its arrival: same lines as a run without it.
    let alone = dir.join("alone");
    assert!(
        orchestrator(&["simulate", "--duration", "8", "--out", s(&alone)])
            .status
            .success()
    );
    let (with, without) = (
        read(&dir.join("out/trajectory.csv")),
        read(&alone.join("trajectory.csv")),
    );
    assert!(lines_of(&with, &[0, 1, 2]) == lines_of(&without, &[0, 1, 2]));
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn removing_a_leaf_and_refusing_or_reassigning_a_leader() {
    let dir = scratch_dir("remove");
    let sim = sim_name("remove");
    let mut bg = Background::start(
        &dir,
        &[
            "spawn",
            "--robots",
            "4",
            "--formation",
            "column",
            "--duration",
            "10",
            "--realtime",
            "2",
            "--wait",
            "block",
            "--sim",
            &sim,
            "--out",
            s(&dir.join("out")),
        ],
    );
    std::thread::sleep(Duration::from_millis(1000));
    let refused = orchestrator(&["remove", "--sim", &sim, "--robot", "1"]);
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("robot 1 leads robot(s) 2: refused; add --reassign"),
        "{err}"
    );
    let leaf = orchestrator(&["remove", "--sim", &sim, "--robot", "3"]);
    assert!(leaf.status.success());
    let unknown = orchestrator(&["remove", "--sim", &sim, "--robot", "3"]);
    assert_eq!(unknown.status.code(), Some(2), "robot 3 is gone");
    let reassign = orchestrator(&["remove", "--sim", &sim, "--robot", "1", "--reassign"]);
    assert!(reassign.status.success());
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.status.success());
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("robot 2 follows robot 0 from tick"), "{log}");

    let rows = read_rows(&dir.join("out/trajectory.csv"));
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
    let summary: serde_json::Value =
        serde_json::from_str(&read(&dir.join("out/summary.json"))).unwrap();
    let s1 = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["id"] == 1)
        .unwrap();
    assert_eq!(s1["last_tick"], r1.last().unwrap().tick);
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn a_joiner_killed_in_its_handshake_leaves_the_run_going() {
    let dir = scratch_dir("join-kill");
    let sim = sim_name("join-kill");
    let mut bg = Background::start_with_env(
        &dir,
        &[
            "spawn",
            "--robots",
            "3",
            "--duration",
            "6",
            "--realtime",
            "2",
            "--wait",
            "block",
            "--sim",
            &sim,
            "--out",
            s(&dir.join("out")),
        ],
        &[("FORMATION_JOIN_DELAY_MS", "5000")],
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut add = Command::new(bin("orchestrator"));
    add.args(["add-follower", "--sim", &sim, "--leader", "0"]);
    let adder = std::thread::spawn(move || run(&mut add));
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
    assert_eq!(add.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&add.stderr).contains("robot 3 did not join"));
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.status.success(), "the run goes on to its end");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains(&format!("robot 3 (pid {joiner}) was killed by signal 9 (SIGKILL) during its handshake; dropped, the run goes on")), "{log}");
    let rows = read_rows(&dir.join("out/trajectory.csv"));
    assert_eq!(rows.len(), 3 * 6001);
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}
