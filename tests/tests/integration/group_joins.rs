//! `add-follower --into-group ROBOT` (issue 22): a joiner's controller runs in the running
//! process of a group of the built-in agent. The joiner is admitted at a boundary as a joiner in
//! a process of its own is, the run's log is byte for byte the in-process run with the same
//! joins and leaves at the same boundaries (`reference_rows_with_membership`), the group's process stays
//! one, and the orchestrator counts the joiner among the group's robots (a removal of it leaves
//! the group running; a kill -9 of the group names it). Refusals name the rule: a robot not in
//! the run, a robot alone in its process, a group of its own program.

use std::collections::BTreeMap;
use std::time::Duration;

use formation_tests::{
    add_follower_to, bin_dir, bus_leftovers, children_of, orchestrator, parse_membership,
    process_alive, reference_rows_with_membership, scratch_dir, Background, MembershipEvent, Run,
    DEFAULT_STALL,
};

/// The tick at which the tool says robot `id` joined: "robot 7 (pid 4242) joined at tick 5310,
/// following robot 6".
fn joined_at(text: &str, id: u32) -> u64 {
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("robot {id} (pid ")) && l.contains(" joined at tick "))
        .unwrap_or_else(|| panic!("no join of robot {id} in:\n{text}"));
    let after = line.split(" joined at tick ").nth(1).expect("a tick");
    after
        .split(',')
        .next()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tick in `{line}`"))
}

/// The pids of the orchestrator's agent processes now.
fn agent_processes(bg: &Background) -> Vec<u32> {
    children_of(bg.pid())
        .into_iter()
        .filter(|(_, c)| c == "agent")
        .map(|(p, _)| p)
        .collect()
}

#[test]
fn a_join_into_a_group_and_a_removal_from_a_group_during_a_paced_run() {
    // A tree of 7 (0 leads 1 and 2; 1 leads 3 and 4; 2 leads 5 and 6), all in one process.
    let mut bg = Run::spawn("group-join")
        .robots(7)
        .formation("tree")
        .robots_per_agent(7)
        .duration(600.0)
        .realtime(2.0)
        .wait("block")
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    let group = agents_of(&kids);
    assert_eq!(group.len(), 1, "one agent process for the seven: {kids:?}");
    let group = group[0];
    // Past the formation's start-up transient (robot 6 near its own slot by 3 s).
    bg.wait_for_tick(3000, DEFAULT_STALL);
    let sim = bg.sim().to_string();
    let add = add_follower_to(&sim, &["--leader", "6", "--into-group", "3"]);
    assert!(add.success(), "{}\n{}", add.stdout, add.stderr);
    let said = format!("{}{}", add.stdout, add.stderr);
    assert!(
        said.contains(&format!("robot 7 (pid {group}) joined at tick ")),
        "{said}"
    );
    let joined = joined_at(&said, 7);
    assert_eq!(
        agent_processes(&bg),
        [group],
        "the joiner runs in the group's process"
    );
    // About 1 s of simulated time behind robot 6 brings it into its slot.
    bg.wait_for_tick(joined + 2000, DEFAULT_STALL);
    let removed = orchestrator(&["remove", "--sim", &sim, "--robot", "7"]);
    assert!(removed.success(), "{}", removed.stderr);
    assert!(process_alive(group), "the group runs robots 0 to 6 on");
    let removed = orchestrator(&["remove", "--sim", &sim, "--robot", "5"]);
    assert!(removed.success(), "{}", removed.stderr);
    let last_removal = joined + 2000;
    bg.wait_for_tick(last_removal + 400, DEFAULT_STALL);
    assert_eq!(agent_processes(&bg), [group], "still the one process");
    bg.signal(libc::SIGINT);
    let out = bg.wait(Duration::from_secs(60));
    assert_eq!(out.code(), Some(130), "{}", out.stderr);

    let membership = parse_membership(&out.file("membership.csv")).expect("membership.csv");
    let events: Vec<(u32, MembershipEvent)> =
        membership.iter().map(|r| (r.robot, r.event)).collect();
    assert_eq!(
        events,
        [
            (7, MembershipEvent::Joined),
            (7, MembershipEvent::Left),
            (5, MembershipEvent::Left)
        ],
        "{membership:?}"
    );
    assert_eq!(membership[0].tick, joined);
    let (left7, left5) = (membership[1].tick, membership[2].tick);
    // Whole ticks, each with exactly the robots in the run then.
    let rows = out.rows();
    let mut by_tick: BTreeMap<u64, Vec<u32>> = BTreeMap::new();
    for r in &rows {
        by_tick.entry(r.tick).or_default().push(r.robot);
    }
    assert!(
        by_tick.len() as u64 > left5,
        "the log runs past the removals"
    );
    for (tick, robots) in &by_tick {
        let want: Vec<u32> = (0..8)
            .filter(|&id| match id {
                7 => (joined..left7).contains(tick),
                5 => *tick < left5,
                _ => true,
            })
            .collect();
        assert_eq!(robots, &want, "tick {tick}");
    }
    // Byte for byte the run in one process with the same joins and leaves at the same
    // boundaries: the joiner's controller in the group is a joiner's controller.
    let scenario = formation_tests::Scenario::load(out.path("scenario.toml").to_str().unwrap())
        .expect("the run's resolved scenario");
    let last_tick = *by_tick.keys().next_back().unwrap();
    let reference = reference_rows_with_membership(&scenario, &membership, last_tick);
    assert_eq!(
        reference.len(),
        rows.len(),
        "rows of the reference and the run"
    );
    if let Some(i) = (0..rows.len()).find(|&i| reference[i] != rows[i]) {
        panic!(
            "first difference at row {i}:\n  run:       {:?}\n  reference: {:?}",
            rows[i], reference[i]
        );
    }
    // The joiner reached its slot 2 m behind robot 6.
    let last = rows
        .iter()
        .rfind(|r| r.robot == 7)
        .expect("rows of robot 7");
    let f = last.formation.expect("a follower's formation error");
    assert!(
        f.separation.abs() < 0.05 && f.bearing.abs() < 0.05,
        "robot 7 at tick {}: separation error {} m, bearing error {} rad",
        last.tick,
        f.separation,
        f.bearing
    );
    for (pid, what) in &kids {
        assert!(!process_alive(*pid), "{what} (pid {pid}) outlived the run");
    }
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

/// The agent processes among a run's children.
fn agents_of(kids: &[(u32, String)]) -> Vec<u32> {
    kids.iter()
        .filter(|(_, c)| c == "agent")
        .map(|(p, _)| *p)
        .collect()
}

#[test]
fn kill_9_of_a_group_names_the_joiner_it_took() {
    let mut bg = Run::spawn("group-join-kill9")
        .robots(3)
        .robots_per_agent(3)
        .duration(600.0)
        .realtime(2.0)
        .tick_timeout(2.0)
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    let group = agents_of(&kids)[0];
    bg.wait_for_tick(100, DEFAULT_STALL);
    let sim = bg.sim().to_string();
    let add = add_follower_to(&sim, &["--leader", "2", "--into-group", "0"]);
    assert!(add.success(), "{}\n{}", add.stdout, add.stderr);
    let joined = joined_at(&format!("{}{}", add.stdout, add.stderr), 3);
    bg.wait_for_tick(joined + 100, DEFAULT_STALL);
    let out = bg.kill_group_expecting(group, "0-3");
    for (pid, what) in &kids {
        assert!(!process_alive(*pid), "{what} (pid {pid}) outlived the run");
    }
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}

#[test]
fn a_join_into_what_is_not_a_running_group_of_the_built_in_agent_is_refused_by_name() {
    // The tool's own check: a joiner in a group runs the group's agent.
    let both = orchestrator(&[
        "add-follower",
        "--leader",
        "0",
        "--into-group",
        "1",
        "--command",
        "my-agent",
    ]);
    assert_eq!(both.code(), Some(2), "{}", both.stderr);
    assert!(
        both.stderr.contains("cannot be used with"),
        "{}",
        both.stderr
    );

    // A 5-robot tree (0 leads 1 and 2, 1 leads 3 and 4): robots 0 and 2 in a group of the
    // built-in agent, 1 and 4 in a group of an own program (the built-in agent's binary, named
    // as a program of one's own), robot 3 alone.
    let generated = Run::simulate("group-join-refused-input/generated")
        .robots(5)
        .formation("tree")
        .duration(0.01)
        .run();
    let dir = scratch_dir("group-join-refused-input/scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tree.toml");
    let agent = bin_dir().join("agent");
    std::fs::write(
        &path,
        format!(
            "{}\n[[groups]]\nrobots = [0, 2]\n\n[[groups]]\nrobots = [1, 4]\nagent = {{ command = [{:?}] }}\n",
            generated.file("scenario.toml"),
            agent.to_str().unwrap()
        ),
    )
    .unwrap();
    let mut bg = Run::spawn("group-join-refused")
        .scenario(&path)
        .duration(600.0)
        .realtime(2.0)
        .unchecked()
        .start();
    bg.wait_for_tick(100, DEFAULT_STALL);
    let sim = bg.sim().to_string();
    let refused = |into: &str, rule: &str| {
        let add = add_follower_to(&sim, &["--leader", "0", "--into-group", into]);
        assert_eq!(add.code(), Some(2), "{}\n{}", add.stdout, add.stderr);
        let said = format!("{}{}", add.stdout, add.stderr);
        assert!(said.contains(rule), "--into-group {into}: {said}");
    };
    refused(
        "42",
        "--into-group 42: robot 42 is not running in this simulation (active: 0, 1, 2, 3, 4)",
    );
    refused(
        "3",
        "--into-group 3: robot 3 runs alone in its process, not in a group",
    );
    refused(
        "4",
        "--into-group 4: robot 4's group runs its own agent program, not the built-in agent",
    );
    // A robot removed from a group is not running, though its group is.
    let removed = orchestrator(&["remove", "--sim", &sim, "--robot", "2"]);
    assert!(removed.success(), "{}", removed.stderr);
    refused(
        "2",
        "--into-group 2: robot 2 is not running in this simulation (active: 0, 1, 3, 4)",
    );
    // The group of robot 0 takes a joiner behind robot 3, whose share it reads from robot 3's
    // own process, and the run goes on with it.
    let add = add_follower_to(&sim, &["--leader", "3", "--into-group", "0"]);
    assert!(add.success(), "{}\n{}", add.stdout, add.stderr);
    let joined = joined_at(&format!("{}{}", add.stdout, add.stderr), 5);
    bg.wait_for_tick(joined + 500, DEFAULT_STALL);
    bg.signal(libc::SIGINT);
    let out = bg.wait(Duration::from_secs(60));
    assert_eq!(out.code(), Some(130), "{}", out.stderr);
    let rows = out.rows();
    assert!(
        rows.iter().any(|r| r.robot == 5 && r.tick >= joined + 500),
        "robot 5 ran on behind robot 3"
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}
