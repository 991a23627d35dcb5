//! Agent processes that host groups of robots (`spawn --robots-per-agent K`): each robot keeps
//! its own controller, state, link and share, so a run in groups writes the bytes `simulate`
//! writes, whatever the groups and the plant's threads; a robot removed from a group leaves the
//! group's process running for the others; a group's process killed names itself and every robot
//! it ran, and the run ends as it does for one robot's agent. The same for the groups a scenario
//! names (`[[groups]]`).

use std::time::Duration;

use formation_tests::{
    agent_of, assert_same_output, bus_leftovers, exclusive, orchestrator, process_alive,
    scratch_dir, Conformance, Run, DEFAULT_STALL,
};

/// A trail tree of `robots` robots, the formation of the large-run tests.
fn tree(run: Run, robots: u32, duration: f64) -> Run {
    run.robots(robots)
        .formation("tree")
        .arg("--law", "trail")
        .duration(duration)
}

#[test]
fn a_1000_robot_trail_tree_one_per_process_and_in_groups_writes_the_bytes_of_simulate() {
    // Ten processes or more that spin for a 1000-robot tick: alone, so that no other test's
    // deadline pays for them.
    let _alone = exclusive();
    // The 2 s (2001 ticks).
    let duration = 2.0;
    // One process per robot starts in about 140 s here and then takes about 85 ms a tick (the
    // whole run 306 s); in groups, some 10 s and a few ms.
    let (startup, tick) = (600.0, 30.0);
    let limit = Duration::from_secs_f64(startup + tick + 2001.0 * 0.3 + 120.0);
    for format in ["csv", "parquet"] {
        let reference = tree(
            Run::simulate(&format!("groups-1000-{format}/simulate")),
            1000,
            duration,
        )
        .arg("--log-format", format)
        .run();
        for (k, threads) in [(100, 1), (7, 2), (1, 2)] {
            if format == "parquet" && k != 100 {
                continue;
            }
            let spawn = tree(
                Run::spawn(&format!("groups-1000-{format}/k{k}-t{threads}")),
                1000,
                duration,
            )
            .arg("--log-format", format)
            .robots_per_agent(k)
            .arg("--threads", threads.to_string())
            .startup_timeout(startup)
            .tick_timeout(tick)
            .start()
            .wait(limit);
            let started = match k {
                1 => "1000 robots (".to_string(),
                _ => format!("1000 robots in {} agent processes", 1000_u32.div_ceil(k)),
            };
            assert!(spawn.stderr.contains(&started), "{}", spawn.stderr);
            assert_same_output(&reference, &spawn);
        }
    }
}

#[test]
fn ten_thousand_robots_in_groups_of_1000_write_the_bytes_of_simulate() {
    // Every robot's share services at once would be 40,000 open files in the orchestrator, twice
    // this machine's hard limit: it holds a group's only until the group's process does. Ten
    // processes of 1,000 robots: alone.
    let _alone = exclusive();
    let duration = 0.05;
    // The start takes 36 to 47 s here, then about 20 ms a tick.
    let (startup, tick) = (600.0, 30.0);
    let limit = Duration::from_secs_f64(startup + tick + 51.0 * 1.0 + 120.0);
    let logs = |run: Run| {
        tree(run, 10_000, duration)
            .arg("--log-format", "parquet")
            .arg("--log-every", "10")
    };
    let reference = logs(Run::simulate("groups-10000/simulate")).run();
    let spawn = logs(Run::spawn("groups-10000/k1000"))
        .robots_per_agent(1000)
        .startup_timeout(startup)
        .tick_timeout(tick)
        .start()
        .wait(limit);
    assert!(
        spawn.stderr.contains("10000 robots in 10 agent processes"),
        "{}",
        spawn.stderr
    );
    assert_same_output(&reference, &spawn);
}

#[test]
fn a_robot_removed_from_a_group_leaves_its_process_running_the_others() {
    let mut bg = Run::spawn("groups-remove")
        .robots(5)
        .formation("column")
        .robots_per_agent(5)
        .duration(8.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let kids = bg.wait_for_children();
    let group = agent_of(&kids, 4);
    assert_eq!(agent_of(&kids, 0), group, "one process for the five robots");
    bg.wait_for_tick(200, DEFAULT_STALL);
    let sim = bg.sim().to_string();
    let removed = orchestrator(&["remove", "--sim", &sim, "--robot", "4"]);
    assert!(removed.success(), "{}", removed.stderr);
    bg.wait_for_tick(600, DEFAULT_STALL);
    assert!(
        process_alive(group),
        "the group's process runs robots 0 to 3 on"
    );
    let out = bg.wait(Duration::from_secs(120));
    assert!(out.success(), "{}", out.stderr);
    let membership = out.file("membership.csv");
    assert!(
        membership.lines().any(|l| l.contains(",4,left,")),
        "{membership}"
    );
    let rows = out.rows();
    let last = rows.iter().map(|r| r.tick).max().unwrap();
    let at_end: Vec<u32> = rows
        .iter()
        .filter(|r| r.tick == last)
        .map(|r| r.robot)
        .collect();
    assert_eq!(
        at_end,
        [0, 1, 2, 3],
        "robot 4 is out, the others ran to the end"
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn kill_9_of_a_group_names_the_process_and_every_robot_it_ran() {
    let mut bg = Run::spawn("groups-kill9")
        .robots(6)
        .formation("tree")
        .robots_per_agent(3)
        .duration(600.0)
        .tick_timeout(2.0)
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    let group = agent_of(&kids, 4);
    assert_eq!(agent_of(&kids, 3), group);
    bg.wait_for_tick(100, DEFAULT_STALL);
    let out = bg.kill_group_expecting(group, "3-5");
    // Whole ticks: every logged tick has all six robots.
    let rows = out.rows();
    assert!(!rows.is_empty());
    assert_eq!(rows.len() % 6, 0, "{} rows: a tick cut short", rows.len());
    for (pid, what) in &kids {
        assert!(!process_alive(*pid), "{what} (pid {pid}) outlived the run");
    }
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}

/// A 5-robot tree (robot 0 leads 1 and 2, robot 1 leads 3 and 4) with `groups` appended, written
/// as `name-input/tree.toml` (beside the runs named `name`, whose scratch directories start
/// empty).
fn tree_with_groups(name: &str, groups: &str) -> std::path::PathBuf {
    let generated = Run::simulate(&format!("{name}-input/generated"))
        .robots(5)
        .formation("tree")
        .duration(0.01)
        .run();
    let text = generated.file("scenario.toml");
    let dir = scratch_dir(&format!("{name}-input/scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tree.toml");
    std::fs::write(&path, format!("{text}\n{groups}")).unwrap();
    path
}

#[test]
fn a_scenarios_named_groups_write_the_bytes_of_simulate() {
    // A leader in a group with a follower of its own (0 and 3: robot 3 follows 1, elsewhere);
    // a leader and its follower in one (1 and 4); robot 2 alone, with --robots-per-agent.
    let path = tree_with_groups(
        "groups-named",
        "[[groups]]\nrobots = [3, 0]\n\n[[groups]]\nrobots = [1, 4]\n",
    );
    let runs = Conformance::new("groups-named")
        .waits(&["block", "spin"])
        .spawn_with(|run| run.robots_per_agent(3))
        .check(|run| run.scenario(&path).duration(1.0));
    for (mode, spawn) in &runs.spawns {
        assert!(
            spawn.stderr.contains("5 robots in 3 agent processes"),
            "{mode}: {}",
            spawn.stderr
        );
    }
    let resolved = runs.reference.file("scenario.toml");
    assert!(resolved.contains("[[groups]]"), "{resolved}");
}

#[test]
fn a_robot_of_a_named_group_stays_in_it() {
    let path = tree_with_groups("groups-whole", "[[groups]]\nrobots = [1, 4]\n");
    let scenario = path.to_str().unwrap();
    let out = orchestrator(&["spawn", "--scenario", scenario, "--external", "4"]);
    assert_eq!(out.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr.contains("--external 4: robot 4 is in groups[0] of the scenario (robots 1, 4), whose robots run in one process here; take it out of the group to run it alone"),
        "{}",
        out.stderr
    );
    let out = orchestrator(&["spawn", "--scenario", scenario, "--remote", "1@B"]);
    assert_eq!(out.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr
            .contains("--remote 1@B: robot 1 is in groups[0] of the scenario (robots 1, 4)"),
        "{}",
        out.stderr
    );
    // A group of a program of its own is `spawn`'s to run.
    let own = tree_with_groups(
        "groups-own",
        "[[groups]]\nrobots = [1, 4]\nagent = { command = [\"my-group-agent\"] }\n",
    );
    let out = orchestrator(&["simulate", "--scenario", own.to_str().unwrap()]);
    assert_eq!(out.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr.contains("robot 1 is controlled by its group's (groups[0]) own process (`my-group-agent`); `simulate` runs the built-in laws only: run this scenario with `spawn`"),
        "{}",
        out.stderr
    );
}

#[test]
fn kill_9_of_a_named_group_names_the_process_and_its_robots() {
    let path = tree_with_groups("groups-named-kill9", "[[groups]]\nrobots = [4, 1, 2]\n");
    let mut bg = Run::spawn("groups-named-kill9")
        .scenario(&path)
        .duration(600.0)
        .tick_timeout(2.0)
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    let group = agent_of(&kids, 4);
    assert_eq!(agent_of(&kids, 1), group);
    assert_ne!(agent_of(&kids, 3), group, "robot 3 alone");
    bg.wait_for_tick(100, DEFAULT_STALL);
    let out = bg.kill_group_expecting(group, "1, 2, 4");
    for (pid, what) in &kids {
        assert!(!process_alive(*pid), "{what} (pid {pid}) outlived the run");
    }
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}
