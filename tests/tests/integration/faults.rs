//! Fault injection against the real processes: `kill -9` of agents, of the plant and of the
//! orchestrator, a hung agent (SIGSTOP), Ctrl-C, at random ticks, seeded (the seed is printed;
//! `FAULT_SEED=N` repeats a run). Every time: a clear end naming the process, nothing left
//! running, nothing left on the bus, and a log of whole ticks.
//!
//! Each test of this file runs alone ([`exclusive`]): each checks how fast the run ends, which
//! two cores shared with another co-simulation would blur.

use std::time::{Duration, Instant};

use formation_tests::{
    agent_of, assert_whole_ticks, bus_leftovers, deadline_after, exclusive, fault_rng,
    process_alive, scratch_dir, wait_until, Background, Finished, Run, STOP_GRACE,
};
use indoc::indoc;
use test_case::test_case;

const ROBOTS: [u32; 3] = [0, 1, 2];
const WAITS: [&str; 3] = ["auto", "block", "spin"];

/// What every fault must leave: no child running, nothing of the run on the bus, and logs of
/// whole ticks. Returns the number of logged ticks.
fn assert_clean_end(run: &Finished, kids: &[(u32, String)]) -> u64 {
    for (pid, name) in kids {
        assert!(!process_alive(*pid), "{name} (pid {pid}) outlived the run");
    }
    assert_eq!(
        bus_leftovers(run.sim()),
        Vec::<String>::new(),
        "left on the bus"
    );
    assert_whole_ticks(&run.path("adaptation.csv"), &ROBOTS);
    assert_whole_ticks(&run.path("trajectory.csv"), &ROBOTS)
}

/// Starts run `name`, 600 s of the 3-robot wedge, and lets it run for `delay` after its
/// processes are up; returns it and its children.
fn long_run(
    name: &str,
    wait: &str,
    tick_timeout: f64,
    delay: Duration,
) -> (Background, Vec<(u32, String)>) {
    let bg = Run::spawn(name)
        .robots(3)
        .wait(wait)
        .duration(600.0)
        .tick_timeout(tick_timeout)
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    std::thread::sleep(delay);
    (bg, kids)
}

/// Waits until the plant has logged rows: the run is past its start-up (a hang before the first
/// tick is the start-up timeout's, see below).
fn wait_for_rows(log: &std::path::Path) {
    let lines = || std::fs::read(log).map_or(0, |b| b.iter().filter(|c| **c == b'\n').count());
    let what = format!("a row in {}", log.display());
    wait_until(&what, Duration::from_secs(20), || {
        (lines() >= 2).then_some(())
    });
}

/// The tick named in "... at tick T ..." of the orchestrator's message.
fn tick_in(err: &str) -> Option<u64> {
    let rest = &err[err.find(" at tick ")? + 9..];
    rest.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

#[test]
fn kill_9_of_an_agent_or_the_plant_at_random_ticks() {
    let _alone = exclusive();
    let mut rng = fault_rng("kill -9");
    scratch_dir("faults-kill9");
    // 16 agents and 8 plants, in random order.
    let mut victims: Vec<Option<u32>> = (0..16).map(|_| Some(rng.u32(0..3))).collect();
    victims.extend([None; 8]);
    rng.shuffle(&mut victims);
    let tick_timeout = 1.0;
    let mut ticks = Vec::new();
    // Entries of iceoryx2's node records, to report what it could not clean (docs/cli.md,
    // "What happens when something fails": a limit of iceoryx2 0.10, not asserted).
    let records = || std::fs::read_dir("/tmp/iceoryx2/nodes").map_or(0, |d| d.count());
    let mut stale = Vec::new();
    for (i, victim) in victims.into_iter().enumerate() {
        let records_before = records();
        let wait = WAITS[rng.usize(0..WAITS.len())];
        let delay = Duration::from_millis(rng.u64(0..700));
        let run = format!("faults-kill9/run-{i}");
        let (mut bg, kids) = long_run(&run, wait, tick_timeout, delay);
        let (pid, name) = match victim {
            Some(robot) => (agent_of(&kids, robot), format!("robot {robot}")),
            None => {
                let plant = kids.iter().find(|(_, c)| c == "plant").expect("a plant");
                (plant.0, "the plant".to_string())
            }
        };
        eprintln!("run {i}: {wait} wait, kill -9 {name} (pid {pid}) after {delay:?}");
        let killed = Instant::now();
        unsafe {
            libc::kill(pid as i32, libc::SIGKILL);
        }
        let o = bg.wait(Duration::from_secs(30));
        let took = killed.elapsed();
        eprintln!("run {i}: the orchestrator ended {took:?} after the kill");
        // Seen at once (the child is reaped), not after the tick timeout: well within it.
        let deadline = deadline_after(Duration::from_secs_f64(tick_timeout));
        assert!(
            took < deadline,
            "run {i}: the orchestrator took {took:?} to end after the kill (deadline {deadline:?})"
        );
        assert_eq!(o.code(), Some(1), "run {i}");
        let err = &o.stderr;
        assert!(
            err.contains(&format!(
                "{name} (pid {pid}) was killed by signal 9 (SIGKILL)"
            )),
            "run {i}: {err}"
        );
        assert!(err.contains("log kept in"), "run {i}: {err}");
        let logged = assert_clean_end(&o, &kids);
        let range = match logged {
            0 => "(no tick)".to_string(),
            n => format!("(ticks 0 to {})", n - 1),
        };
        assert!(
            err.contains(&range),
            "run {i}: the message names {range}: {err}"
        );
        if victim.is_some() {
            // The plant stopped at the tick the dead agent did not answer.
            assert_eq!(tick_in(err), Some(logged), "run {i}: {err}");
        }
        ticks.push(logged);
        if records() > records_before {
            stale.push(format!("run {i} ({name} after {delay:?}, {logged} ticks)"));
        }
    }
    eprintln!("ticks logged before each kill: {ticks:?}");
    eprintln!(
        "kills after which iceoryx2 left a node record it cannot remove: {} of 24 {stale:?}",
        stale.len()
    );
    assert!(
        ticks.iter().any(|t| *t > 0),
        "at least one kill landed mid-run"
    );
}

/// Kills a process that a failing test left stopped (a stopped process ignores the SIGTERM
/// its dying orchestrator sends it).
struct KillOnDrop(u32);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if process_alive(self.0) {
            unsafe {
                libc::kill(self.0 as i32, libc::SIGKILL);
            }
        }
    }
}

#[test]
fn a_hung_agent_is_named_after_the_tick_timeout() {
    let _alone = exclusive();
    let mut rng = fault_rng("SIGSTOP");
    scratch_dir("faults-sigstop");
    let tick_timeout = 0.5;
    for i in 0..4 {
        let robot = rng.u32(0..3);
        let wait = WAITS[rng.usize(0..WAITS.len())];
        let delay = Duration::from_millis(rng.u64(0..500));
        let run = format!("faults-sigstop/run-{i}");
        let (mut bg, kids) = long_run(&run, wait, tick_timeout, Duration::ZERO);
        wait_for_rows(&bg.out().join("trajectory.csv"));
        std::thread::sleep(delay);
        let victim = agent_of(&kids, robot);
        let _guard = KillOnDrop(victim);
        eprintln!("run {i}: {wait} wait, SIGSTOP robot {robot} (pid {victim}) after {delay:?}");
        let stopped = Instant::now();
        unsafe {
            libc::kill(victim as i32, libc::SIGSTOP);
        }
        let o = bg.wait(Duration::from_secs(30));
        let took = stopped.elapsed();
        eprintln!("run {i}: the orchestrator ended {took:?} after the SIGSTOP");
        let deadline = deadline_after(Duration::from_secs_f64(tick_timeout));
        assert!(
            took < deadline,
            "run {i}: took {took:?} (deadline {deadline:?})"
        );
        assert_eq!(o.code(), Some(1));
        let err = &o.stderr;
        assert!(
            err.contains(&format!(
                "robot {robot} (pid {victim}) sent no command for tick"
            )),
            "run {i}: {err}"
        );
        assert!(err.contains(&format!("within {tick_timeout} s")), "{err}");
        assert_clean_end(&o, &kids);
    }
}

#[test]
fn an_agent_that_never_comes_up_is_named_after_the_startup_timeout() {
    let _alone = exclusive();
    // Robot 1 is left to be started by hand, and never is.
    let startup = Duration::from_secs(1);
    let run = Run::spawn("faults-startup")
        .robots(3)
        .external(1)
        .startup_timeout(startup.as_secs_f64())
        .unchecked();
    let started = Instant::now();
    let o = run.run();
    let took = started.elapsed();
    let deadline = deadline_after(startup);
    assert!(took < deadline, "took {took:?} (deadline {deadline:?})");
    assert_eq!(o.code(), Some(1));
    let err = &o.stderr;
    assert!(err.contains("no hello from robot(s) 1 within 1s"), "{err}");
    assert!(err.contains("(no tick)"), "{err}");
    assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
    assert_eq!(assert_whole_ticks(&o.path("trajectory.csv"), &ROBOTS), 0);
}

#[test]
fn ctrl_c_at_random_ticks_exits_130_with_whole_ticks() {
    let _alone = exclusive();
    let mut rng = fault_rng("Ctrl-C");
    scratch_dir("faults-ctrlc");
    for i in 0..6 {
        let wait = WAITS[rng.usize(0..WAITS.len())];
        let delay = Duration::from_millis(rng.u64(0..600));
        let mut bg = Run::spawn(&format!("faults-ctrlc/run-{i}"))
            .robots(3)
            .wait(wait)
            .duration(600.0)
            .unchecked()
            .start();
        let kids = bg.wait_for_children();
        std::thread::sleep(delay);
        eprintln!("run {i}: {wait} wait, SIGINT after {delay:?}");
        bg.signal(libc::SIGINT);
        let o = bg.wait(Duration::from_secs(20));
        assert_eq!(o.code(), Some(130), "run {i}");
        let err = &o.stderr;
        assert!(err.contains("interrupted "), "run {i}: {err}");
        let logged = assert_clean_end(&o, &kids);
        let said = match err.find("interrupted after tick ") {
            Some(at) => err[at + 23..]
                .split(|c: char| !c.is_ascii_digit())
                .next()
                .and_then(|t| t.parse::<u64>().ok())
                .map(|t| t + 1),
            None => Some(0),
        };
        assert_eq!(
            said,
            Some(logged),
            "run {i}: the message names the last logged tick"
        );
    }
}

#[test]
fn a_killed_orchestrator_takes_its_children_and_the_name_is_free_again() {
    let _alone = exclusive();
    let mut rng = fault_rng("kill -9 orchestrator");
    scratch_dir("faults-orchestrator");
    for i in 0..3 {
        let wait = WAITS[rng.usize(0..WAITS.len())];
        let delay = Duration::from_millis(rng.u64(0..600));
        let mut bg = Run::spawn(&format!("faults-orchestrator/run-{i}-a"))
            .robots(3)
            .wait(wait)
            .duration(600.0)
            .unchecked()
            .start();
        let kids = bg.wait_for_children();
        std::thread::sleep(delay);
        eprintln!("run {i}: {wait} wait, kill -9 the orchestrator after {delay:?}");
        bg.signal(libc::SIGKILL);
        let a = bg.wait(Duration::from_secs(10));
        // Its children are told (SIGTERM) when it dies, and end by themselves.
        let start = Instant::now();
        let what = format!("run {i}: the children {kids:?} of the killed orchestrator to end");
        // They flush the log and leave within the plant's wait for its agents (2 s) and the
        // stop's grace.
        wait_until(&what, deadline_after(STOP_GRACE), || {
            (!kids.iter().any(|(p, _)| process_alive(*p))).then_some(())
        });
        eprintln!("run {i}: children gone {:?} after", start.elapsed());
        // The plant flushed the log on its way out.
        assert_whole_ticks(&a.path("trajectory.csv"), &ROBOTS);
        // The next run of the same name cleans up what the dead one left, runs (the name is
        // free again: the run fails the test unless it exits 0), leaves nothing.
        let b = Run::spawn(&format!("faults-orchestrator/run-{i}-b"))
            .sim(a.sim())
            .robots(3)
            .duration(1.0)
            .run();
        assert_eq!(assert_whole_ticks(&b.path("trajectory.csv"), &ROBOTS), 1001);
        assert_eq!(bus_leftovers(b.sim()), Vec::<String>::new());
    }
}

#[test_case(
    "huge-gains",
    indoc! {"
        [follower_gains]
        k1 = 5e9
    "},
    "numerical fault: robot 1 at tick 0: u_r = 2.3568507872943024e11 V is beyond the sanity bound of ±1e8 V (plant.sanity.max_voltage)",
    0
    ; "huge follower gains make the first command absurd"
)]
#[test_case(
    "unbounded",
    indoc! {"
        [follower_gains]
        k1 = 5e9
        [plant.sanity]
        max_voltage = 1e300
        max_speed = 1e300
        max_turn_rate = 1e300
        max_distance = 1e300
    "},
    "numerical fault: robot 2 at tick 28: u_r = NaN is not a finite number",
    28
    ; "with the bounds lifted the numbers overflow a few ticks later"
)]
fn a_numerical_fault_stops_both_runs_naming_robot_tick_and_quantity(
    name: &str,
    lines: &str,
    fault: &str,
    ticks: u64,
) {
    let _alone = exclusive();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/wedge-s-curve.toml"
    ))
    .unwrap();
    // The s-curve with `lines` appended.
    let dir = format!("faults-numerical/{name}");
    let file = scratch_dir(&dir).join(format!("{name}.toml"));
    std::fs::write(&file, format!("{base}\n{lines}")).unwrap();
    let reference = Run::simulate(&format!("{dir}/simulate"))
        .scenario(&file)
        .unchecked()
        .run();
    assert_eq!(reference.code(), Some(1));
    let err = &reference.stderr;
    assert!(err.contains(fault), "{err}");
    assert_eq!(
        assert_whole_ticks(&reference.path("trajectory.csv"), &ROBOTS),
        ticks
    );

    let cosim = Run::spawn(&format!("{dir}/spawn"))
        .robots(3)
        .scenario(&file)
        .unchecked()
        .run();
    assert_eq!(cosim.code(), Some(1));
    let err = &cosim.stderr;
    assert!(err.contains(&format!("plant: error: {fault}")), "{err}");
    // The orchestrator's last word says it all by itself.
    let last = err.lines().last().unwrap_or("");
    assert!(last.starts_with(&format!("error: {fault}")), "{err}");
    assert!(
        last.contains("the other processes were stopped; log kept in"),
        "{last}"
    );
    let range = match ticks {
        0 => "(no tick)".to_string(),
        n => format!("(ticks 0 to {})", n - 1),
    };
    assert!(last.ends_with(&range), "{last}");
    assert_eq!(
        std::fs::read(cosim.path("trajectory.csv")).unwrap(),
        std::fs::read(reference.path("trajectory.csv")).unwrap(),
        "both runs log the same ticks before the fault"
    );
    assert_eq!(bus_leftovers(cosim.sim()), Vec::<String>::new());
}

/// The plant's last word is read however late the orchestrator first looks: the orchestrator is
/// stopped (SIGSTOP) as soon as its agents are up, the plant faults at tick 0 and exits
/// meanwhile, and the orchestrator, continued, still names robot, tick and quantity. A status
/// port is only read by a process that looked while the port existed; the orchestrator reads
/// the plant's first status before it starts any agent.
#[test]
fn a_fault_reaches_an_orchestrator_that_was_stopped_until_the_plant_ended() {
    let _alone = exclusive();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/wedge-s-curve.toml"
    ))
    .unwrap();
    let dir = "faults-numerical/stopped-orchestrator";
    let file = scratch_dir(dir).join("huge-gains.toml");
    std::fs::write(&file, format!("{base}\n[follower_gains]\nk1 = 5e9\n")).unwrap();
    let mut run = Run::spawn(&format!("{dir}/spawn"))
        .robots(3)
        .scenario(&file)
        .unchecked()
        .start();
    let pid = run.pid();
    // The plant cannot tick before the last agent is up; the orchestrator is stopped then.
    let kids = wait_until(
        "the orchestrator's 3 agents",
        Duration::from_secs(30),
        || {
            let kids = formation_tests::children_of(pid);
            let agents = kids.iter().filter(|(_, c)| c == "agent").count();
            (agents == ROBOTS.len() || !process_alive(pid)).then_some(kids)
        },
    );
    run.signal(libc::SIGSTOP);
    // SIGCONT whatever happens below, so that a failing test leaves no stopped orchestrator.
    struct Continue(u32);
    impl Drop for Continue {
        fn drop(&mut self) {
            unsafe {
                libc::kill(self.0 as i32, libc::SIGCONT);
            }
        }
    }
    let resume = Continue(pid);
    if let Some((plant, _)) = kids.iter().find(|(_, c)| c == "plant") {
        // The plant waits at most 2 s for the agents to leave after its stop frame.
        wait_until("the plant's end", Duration::from_secs(30), || {
            (!process_alive(*plant)).then_some(())
        });
    }
    drop(resume);
    let out = run.wait(Duration::from_secs(60));
    assert_eq!(out.code(), Some(1), "{}", out.stderr);
    let last = out.stderr.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error: numerical fault: robot 1 at tick 0: u_r = "),
        "{}",
        out.stderr
    );
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}
