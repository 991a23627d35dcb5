//! Large formations: `simulate` spreads a run of 256 robots or more over threads
//! (plant::parallel), formats its CSV rows and encodes its Parquet parts on them too, and its
//! logs are the same, byte for byte, for any number of them; `spawn` sizes its bus by the run
//! (`--max-robots`: the frame's entries, every service's ports), so a formation of more than 64
//! robots runs one process per robot, or in groups, with `simulate`'s bytes.

use std::time::Duration;

use formation_tests::{
    add_follower_to, assert_same_output, assert_whole_ticks, bus_leftovers, exclusive, Conformance,
    Run,
};

fn tree(name: &str, robots: u32, threads: u32, format: &str) -> formation_tests::Finished {
    Run::simulate(name)
        .robots(robots)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.3)
        .arg("--threads", threads.to_string())
        .arg("--log-format", format)
        .run()
}

#[test]
fn a_large_tree_logs_the_same_bytes_on_one_thread_and_on_three() {
    // Every core, or a hundred processes: alone, so that no other test's deadline pays.
    let _alone = exclusive();
    let one = tree("scale-threads-1", 600, 1, "csv");
    let three = tree("scale-threads-3", 600, 3, "csv");
    assert_eq!(one.rows().len(), 600 * 301, "every robot, every tick");
    assert_same_output(&one, &three);
}

#[test]
fn a_large_tree_logs_the_same_parquet_bytes_on_one_thread_and_on_two_and_three() {
    // Every core, or a hundred processes: alone, so that no other test's deadline pays.
    let _alone = exclusive();
    let one = tree("scale-parquet-threads-1", 600, 1, "parquet");
    // 180,600 rows: parts of 65,536 rows and more close at tick boundaries, the last at the end.
    let parts = std::fs::read_dir(one.out.join("trajectory.parquet"))
        .unwrap()
        .count();
    assert_eq!(parts, 3, "two full parts and the last");
    for threads in [2, 3] {
        let other = tree(
            &format!("scale-parquet-threads-{threads}"),
            600,
            threads,
            "parquet",
        );
        assert_same_output(&one, &other);
    }
}

#[test]
fn simulate_holds_ten_thousand_robots_and_refuses_one_more() {
    // Every core, or a hundred processes: alone, so that no other test's deadline pays.
    let _alone = exclusive();
    let run = Run::simulate("scale-10k")
        .robots(10_000)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.002)
        .run();
    assert_eq!(run.rows().len(), 10_000 * 3);
    let refused = Run::simulate("scale-10k-plus-1")
        .robots(10_001)
        .formation("tree")
        .duration(0.002)
        .unchecked()
        .run();
    assert_eq!(refused.code(), Some(2));
    assert!(refused.stderr.contains("10000"), "{}", refused.stderr);
}

#[test]
fn spawn_runs_a_100_robot_trail_tree_one_process_each_with_the_bytes_of_simulate() {
    // Every core, or a hundred processes: alone, so that no other test's deadline pays.
    let _alone = exclusive();
    let (startup, tick) = (90.0, 10.0);
    // 501 ticks at well under 100 ms each on a loaded 2-core machine (measured: 12 ms), after
    // the startup of 101 processes.
    let limit = Duration::from_secs_f64(startup + tick + 501.0 * 0.1 + 60.0);
    for format in ["csv", "parquet"] {
        let runs = Conformance::new(&format!("scale-spawn-100-{format}"))
            .waits(&["auto"])
            .within(limit)
            .spawn_with(move |run| run.startup_timeout(startup).tick_timeout(tick))
            .check(|run| {
                run.robots(100)
                    .formation("tree")
                    .arg("--law", "trail")
                    .arg("--log-format", format)
                    .duration(0.5)
            });
        if format == "csv" {
            assert_eq!(
                runs.reference.rows().len(),
                100 * 501,
                "every robot, every tick"
            );
        }
    }
}

/// iceoryx2 holds files open for every service and port, so a large run needs more open files
/// than some systems let a process have at first (`ulimit -n`): `spawn` raises its soft limit
/// up to the hard one, and refuses a run past the hard limit before it starts anything, saying
/// which process would run out and what fits (without this, iceoryx2 failed midway with
/// `InternalFailure`).
#[test]
fn a_run_past_the_limit_of_open_files_is_refused_and_one_within_it_raises_it() {
    let _alone = exclusive();
    let fleet = |name: &str, per_agent: u32, soft: u64, hard: u64| {
        Run::spawn(name)
            .robots(200)
            .formation("tree")
            .robots_per_agent(per_agent)
            .duration(0.05)
            .open_files(soft, hard)
    };
    let refused = fleet("scale-files-plant", 1, 300, 600).unchecked().run();
    assert_eq!(refused.code(), Some(2), "{}", refused.stderr);
    let want = "a run of 200 robots needs about 859 open files in the plant (3 an agent process: its commands), more than this system lets a process open (ulimit -n: soft limit 300, hard limit 600). Here a run holds at most 114 agent processes, at most 28 robots to an agent process (--robots-per-agent); or raise the hard limit";
    assert!(refused.stderr.contains(want), "{}", refused.stderr);
    let group = fleet("scale-files-group", 200, 300, 2500).unchecked().run();
    assert_eq!(group.code(), Some(2), "{}", group.stderr);
    let want = "needs about 2656 open files in its agent process of 200 robots (12 a robot it runs: their share services and ports), more than this system lets a process open (ulimit -n: soft limit 300, hard limit 2500). Here a run holds at most 748 agent processes, at most 187 robots to an agent process (--robots-per-agent)";
    assert!(group.stderr.contains(want), "{}", group.stderr);
    // Nothing was started: no bus, no log.
    for run in [&refused, &group] {
        assert_eq!(bus_leftovers(run.sim()), Vec::<String>::new());
        assert!(!run.path("trajectory.csv").exists());
    }
    // A soft limit of 300 is too few for an agent process of 100 robots (about 1,456 files);
    // the hard one of 4096 is room enough, and the run goes through. A hard limit of 600 holds
    // groups of 20 but not the 800 files of every robot's share services at once: the
    // orchestrator makes a group's shares once the groups before hold theirs, and the run goes
    // through too.
    for (name, per_agent, hard) in [
        ("scale-files-raised", 100, 4096),
        ("scale-files-paced", 20, 600),
    ] {
        let run = fleet(name, per_agent, 300, hard).run();
        assert_eq!(
            assert_whole_ticks(&run.path("trajectory.csv"), &(0..200).collect::<Vec<_>>()),
            51,
            "{name}"
        );
    }
}

/// The bus has room for the run's processes and `--join-processes` joiners of their own
/// process (each costs every robot's share ports a slot): one more is refused naming the flag,
/// while a join into a running group's process needs no room and goes on.
#[test]
fn a_join_past_the_room_for_processes_is_refused_and_a_join_into_a_group_is_not() {
    let mut bg = Run::spawn("scale-join-processes")
        .robots(4)
        .formation("wedge")
        .robots_per_agent(2)
        .arg("--join-processes", "1")
        .duration(6.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    let first = add_follower_to(&sim, &["--leader", "1", "--bearing", "180"]);
    assert!(first.success(), "{}", first.stderr);
    let second = add_follower_to(&sim, &["--leader", "2", "--bearing", "180"]);
    assert_eq!(second.code(), Some(2), "{}", second.stderr);
    assert!(
        second.stderr.contains(
            "no room for another agent process: the simulation admits 3 at once, 3 running (spawn --join-processes)"
        ),
        "{}",
        second.stderr
    );
    let into = add_follower_to(
        &sim,
        &["--leader", "2", "--bearing", "180", "--into-group", "0"],
    );
    assert!(into.success(), "{}", into.stderr);
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.success(), "the run goes on: {}", out.stderr);
}

#[test]
fn a_join_past_the_bus_of_max_robots_is_refused_naming_the_flag() {
    let mut bg = Run::spawn("scale-full-bus")
        .robots(3)
        .arg("--max-robots", "3")
        .duration(6.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    let add = add_follower_to(&sim, &["--leader", "1", "--bearing", "180"]);
    assert_eq!(add.code(), Some(2), "{}", add.stderr);
    assert!(
        add.stderr.contains(
            "no robot id left: all 3 ids (0 to 2) are in the run or on their way out (the simulation holds 3 robots; start it with a larger --max-robots)"
        ),
        "{}",
        add.stderr
    );
    let out = bg.wait(Duration::from_secs(60));
    assert!(out.success(), "the run goes on: {}", out.stderr);
}
