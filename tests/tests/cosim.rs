//! The multi-process co-simulation as a user runs it: `orchestrator spawn` against the
//! single-process `simulate`, byte for byte, in every wait mode; its processes; and every fault.

use std::time::Duration;

use formation_tests::{
    bus_leftovers, children_of, orchestrator, process_alive, read, read_rows, scratch_dir,
    sim_name, Background,
};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

/// `spawn` writes the same `trajectory.csv` as `simulate`, byte for byte.
fn spawn_matches_simulate(scenario: &str, duration: &str, wait: &str) {
    let test = format!("match-{scenario}-{wait}");
    let dir = scratch_dir(&test);
    let (reference, cosim) = (dir.join("simulate"), dir.join("spawn"));
    let sim = sim_name(&test);
    let out = orchestrator(&[
        "simulate",
        "--scenario",
        scenario,
        "--duration",
        duration,
        "--out",
        s(&reference),
    ]);
    assert!(out.status.success());
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--scenario",
        scenario,
        "--duration",
        duration,
        "--wait",
        wait,
        "--sim",
        &sim,
        "--out",
        s(&cosim),
    ]);
    assert!(out.status.success(), "spawn failed");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("separation (m)"),
        "the summary is printed:\n{stdout}"
    );
    let (a, b) = (
        read(&reference.join("trajectory.csv")),
        read(&cosim.join("trajectory.csv")),
    );
    assert!(a.lines().count() > 1000);
    if a != b {
        let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
        panic!("trajectory.csv differs from simulate's, first at line {first:?}");
    }
    assert_eq!(
        read(&reference.join("summary.json")),
        read(&cosim.join("summary.json"))
    );
    assert!(
        read(&reference.join("adaptation.csv")) == read(&cosim.join("adaptation.csv")),
        "adaptation.csv differs from simulate's"
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn s_curve_spawn_equals_simulate_block() {
    spawn_matches_simulate("wedge-s-curve", "20", "block");
}

#[test]
fn s_curve_spawn_equals_simulate_spin() {
    spawn_matches_simulate("wedge-s-curve", "20", "spin");
}

#[test]
fn s_curve_spawn_equals_simulate_auto() {
    spawn_matches_simulate("wedge-s-curve", "20", "auto");
}

#[test]
fn right_angle_spawn_equals_simulate_block() {
    spawn_matches_simulate("wedge-right-angle", "10", "block");
}

#[test]
fn right_angle_spawn_equals_simulate_spin() {
    spawn_matches_simulate("wedge-right-angle", "10", "spin");
}

#[test]
fn right_angle_spawn_equals_simulate_auto() {
    spawn_matches_simulate("wedge-right-angle", "10", "auto");
}

/// Waits until the orchestrator has its plant and three agents running; returns them.
fn wait_for_children(bg: &Background) -> Vec<(u32, String)> {
    let start = std::time::Instant::now();
    loop {
        let kids = children_of(bg.pid());
        if kids.iter().filter(|(_, c)| c == "agent").count() == 3
            && kids.iter().any(|(_, c)| c == "plant")
        {
            return kids;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "children never appeared: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts `orchestrator spawn --robots 3` on simulation `sim` into `dir/out`, with `extra` flags.
fn spawn_3(dir: &std::path::Path, sim: &str, out: &str, extra: &[&str]) -> Background {
    let out = dir.join(out);
    let mut args = vec!["spawn", "--robots", "3", "--sim", sim, "--out", s(&out)];
    args.extend_from_slice(extra);
    Background::start(dir, &args)
}

/// The pid of robot `robot`'s agent among `kids`: its command line names it.
fn agent_of(kids: &[(u32, String)], robot: u32) -> u32 {
    let flag = format!("--robot\u{0}{robot}\u{0}");
    kids.iter()
        .map(|(p, _)| *p)
        .find(|p| read(std::path::Path::new(&format!("/proc/{p}/cmdline"))).contains(&flag))
        .unwrap_or_else(|| panic!("no agent of robot {robot} among {kids:?}"))
}

#[test]
fn plant_and_agents_are_separate_processes_and_all_end() {
    let dir = scratch_dir("processes");
    let sim = sim_name("processes");
    let mut bg = spawn_3(&dir, &sim, "out", &["--wait", "block", "--duration", "20"]);
    let kids = wait_for_children(&bg);
    let pids: Vec<u32> = kids.iter().map(|(p, _)| *p).collect();
    assert_eq!(pids.len(), 4, "{kids:?}");
    let mut distinct = pids.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 4);
    let out = bg.wait(Duration::from_secs(120));
    assert!(out.status.success());
    for pid in pids {
        assert!(!process_alive(pid), "process {pid} outlived the run");
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
    assert_eq!(read_rows(&dir.join("out/trajectory.csv")).len(), 3 * 20_001);
}

#[test]
fn a_killed_agent_stops_the_run_with_its_name_and_keeps_the_log() {
    let dir = scratch_dir("kill9");
    let sim = sim_name("kill9");
    let mut bg = spawn_3(
        &dir,
        &sim,
        "out",
        &["--wait", "block", "--duration", "60", "--tick-timeout", "2"],
    );
    let kids = wait_for_children(&bg);
    std::thread::sleep(Duration::from_millis(300));
    let victim = agent_of(&kids, 1);
    unsafe {
        libc::kill(victim as i32, libc::SIGKILL);
    }
    let out = bg.wait(Duration::from_secs(10));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("robot 1 (pid {victim}) was killed by signal 9")),
        "{err}"
    );
    assert!(err.contains("log kept in"), "{err}");
    let rows = read_rows(&dir.join("out/trajectory.csv"));
    assert!(
        !rows.is_empty() && rows.len().is_multiple_of(3),
        "whole ticks of 3 rows: {}",
        rows.len()
    );
    for (pid, _) in kids {
        assert!(!process_alive(pid), "process {pid} outlived the run");
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn a_silent_agent_times_out_with_its_name() {
    let dir = scratch_dir("sigstop");
    let sim = sim_name("sigstop");
    let mut bg = spawn_3(
        &dir,
        &sim,
        "out",
        &[
            "--wait",
            "spin",
            "--duration",
            "60",
            "--tick-timeout",
            "0.5",
        ],
    );
    let kids = wait_for_children(&bg);
    std::thread::sleep(Duration::from_millis(300));
    let victim = agent_of(&kids, 2);
    unsafe {
        libc::kill(victim as i32, libc::SIGSTOP);
    }
    let out = bg.wait(Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("robot 2 (pid {victim}) sent no command for tick")),
        "{err}"
    );
    assert!(err.contains("within 0.5 s"), "{err}");
    read_rows(&dir.join("out/trajectory.csv"));
    for (pid, _) in kids {
        assert!(!process_alive(pid), "process {pid} outlived the run");
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn ctrl_c_flushes_the_log_and_exits_130() {
    let dir = scratch_dir("ctrlc");
    let sim = sim_name("ctrlc");
    let mut bg = spawn_3(&dir, &sim, "out", &["--wait", "block", "--duration", "60"]);
    let kids = wait_for_children(&bg);
    std::thread::sleep(Duration::from_millis(300));
    unsafe {
        libc::kill(bg.pid() as i32, libc::SIGINT);
    }
    let out = bg.wait(Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(130));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("interrupted after tick"), "{err}");
    let csv = read(&dir.join("out/trajectory.csv"));
    assert!(csv.ends_with('\n'), "the log ends with a complete line");
    let rows = read_rows(&dir.join("out/trajectory.csv"));
    assert!(rows.len() >= 3 && rows.len().is_multiple_of(3));
    for (pid, _) in kids {
        assert!(!process_alive(pid));
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn two_names_run_side_by_side_and_a_taken_name_is_refused() {
    let dir = scratch_dir("names");
    let (a, b) = (sim_name("names-a"), sim_name("names-b"));
    // The first runs until stopped, so it is surely running while the others start.
    let mut first = Background::start(
        &dir,
        &[
            "spawn",
            "--robots",
            "3",
            "--realtime",
            "1",
            "--duration",
            "inf",
            "--sim",
            &a,
            "--out",
            s(&dir.join("a")),
        ],
    );
    wait_for_children(&first);
    let other = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--wait",
        "block",
        "--duration",
        "1",
        "--sim",
        &b,
        "--out",
        s(&dir.join("b")),
    ]);
    assert!(
        other.status.success(),
        "a second name runs beside the first"
    );
    let same = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--wait",
        "block",
        "--duration",
        "1",
        "--sim",
        &a,
        "--out",
        s(&dir.join("c")),
    ]);
    assert_eq!(same.status.code(), Some(3));
    let err = String::from_utf8_lossy(&same.stderr);
    assert!(
        err.contains(&format!(
            "a simulation named `{a}` is already running (orchestrator pid {})",
            first.pid()
        )),
        "{err}"
    );
    assert!(
        !dir.join("c/trajectory.csv").exists(),
        "the refused run wrote nothing"
    );
    unsafe {
        libc::kill(first.pid() as i32, libc::SIGINT);
    }
    assert_eq!(first.wait(Duration::from_secs(20)).status.code(), Some(130));
    assert_eq!(bus_leftovers(&a), Vec::<String>::new());
    assert_eq!(bus_leftovers(&b), Vec::<String>::new());
}

#[test]
fn robots_must_match_the_scenario() {
    let dir = scratch_dir("robots-mismatch");
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "4",
        "--sim",
        &sim_name("mismatch"),
        "--out",
        s(&dir),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--robots 4: scenario wedge-s-curve has 3 robots"),
        "{err}"
    );
}

#[test]
fn a_killed_orchestrator_leaves_nothing_that_stops_the_next_run() {
    let dir = scratch_dir("killed-orchestrator");
    let sim = sim_name("killed-orchestrator");
    let mut bg = spawn_3(&dir, &sim, "a", &["--wait", "block", "--duration", "60"]);
    let kids = wait_for_children(&bg);
    unsafe {
        libc::kill(bg.pid() as i32, libc::SIGKILL);
    }
    let _ = bg.wait(Duration::from_secs(10));
    // Its children are told to die with it.
    let start = std::time::Instant::now();
    while kids.iter().any(|(p, _)| process_alive(*p)) {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "children outlived the orchestrator"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // The next run of the same name cleans up what the dead one left, runs, and leaves nothing.
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "3",
        "--duration",
        "1",
        "--sim",
        &sim,
        "--out",
        s(&dir.join("b")),
    ]);
    assert!(out.status.success(), "the name is free again");
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn more_robots_than_the_bus_holds_is_refused_before_anything_starts() {
    let dir = scratch_dir("too-many");
    let sim = sim_name("too-many");
    let out = orchestrator(&[
        "spawn",
        "--robots",
        "65",
        "--formation",
        "column",
        "--sim",
        &sim,
        "--out",
        s(&dir),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("robot id 64 is above the bus limit: a co-simulation holds robot ids 0 to 63"),
        "{err}"
    );
    assert!(!dir.join("trajectory.csv").exists());
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}
