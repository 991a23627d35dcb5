//! Every scenario validation rule, each bad scenario beside the message it must produce.

use formation_tests::Scenario;
use indoc::indoc;
use test_case::test_case;

const HEAD: &str = r#"
name = "t"
duration = 1.0
[reference]
mode = "turn-rate"
speed = [{ value = 5.0 }]
turn_rate = [{ value = 0.5 }]
"#;

const LEADER: &str = r#"
[[robots]]
id = 0
pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
"#;

fn follower(id: u32, leader: u32) -> String {
    format!(
        "[[robots]]\nid = {id}\nleader = {leader}\nseparation = 2.0\nbearing_deg = 120.0\npose = {{ x = -1.0, y = 0.0, theta_deg = 0.0 }}\n"
    )
}

fn error_of(text: &str) -> String {
    match Scenario::from_toml(text, "bad.toml") {
        Ok(_) => panic!("scenario was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_good_scenario_loads_and_fills_defaults() {
    let s = Scenario::from_toml(&format!("{HEAD}{LEADER}{}", follower(1, 0)), "good.toml").unwrap();
    assert_eq!(s.step, 0.001);
    assert_eq!(s.plant.body.mass, 4.0);
    let f = s.robots[1].friction.expect("friction drawn");
    for mu in f.to_array() {
        assert!((0.0..1.0).contains(&mu));
    }
    assert_eq!(
        s.robots[1].controller.as_ref().map(|c| c.law.as_str()),
        Some("paper")
    );
    // The resolved text reads back to the same scenario.
    assert_eq!(Scenario::from_toml(&s.to_toml(), "again").unwrap(), s);
}

/// One test per validation rule: each bad scenario, inline, and the message it must produce.
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 7
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: leader 7 is not a robot (robots: 0, 1)"
    ; "an unknown leader id"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robots: robot id 0 appears more than once"
    ; "a duplicate robot id"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 1
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: a robot cannot follow itself (leader = 1)"
    ; "a robot following itself"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 2
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 2
        leader = 1
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robots: the leader graph has a cycle: 1 -> 2 -> 1"
    ; "a cycle in the leader graph"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 1
        leader = 2
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 2
        leader = 1
        separation = 2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robots: every robot has a leader, so none tracks the reference (leave `leader` out of one)"
    ; "no robot without a leader"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        step = 0.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: step: must be > 0 (got 0)"
    ; "a step of zero"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        step = 0.3
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: step: 0.3 s does not divide duration 1 s into whole ticks"
    ; "a step that does not divide the duration"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = nan, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robots[0].pose.x: must be a finite number (got NaN)"
    ; "a non-finite number"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [leader_gains]
        k1 = inf

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: leader_gains.k1: must be a finite number (got inf)"
    ; "an infinite gain"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: a follower needs `separation`"
    ; "a follower without separation"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        bearing_deg = 10.0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: `bearing_deg` is set but the robot has no `leader`"
    ; "a bearing on a leader"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        controller = "pid"
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: unknown controller `pid` (known: paper, paper-no-nn, trail; a law of your own needs `agent = { command = [...] }`)"
    ; "an unknown controller"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        controller = { law = "paper", kp = 2.0 }
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: controller `paper`: unknown field `kp`, expected one of `neural_network`, `k1`, `k2`, `k3`, `eta1`, `eta2`, `eta3`"
    ; "an unknown key of a law"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        controller = { law = "paper", k1 = -1.0 }
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: controller `paper`: `k1` must be a finite number >= 0 (got -1)"
    ; "a negative gain of a law"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        controller = { k1 = 1.0 }
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robots[0].controller: a controller table needs `law = \"NAME\"` besides the law's parameters (at line 10, column 14)"
    ; "a controller table without a law"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        agent = { command = [] }
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: `agent` needs `command = [...]` (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"]) or, on another host, `program = \"NAME\"`"
    ; "an agent without a command"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        agent = { program = "/bin/sh" }
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: `agent.program = \"/bin/sh\"` is not a program name: use 1 to 32 letters, digits, `-` or `_`"
    ; "an agent program that is not a name"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        robots = []
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]
    "#},
    "bad.toml: robots: the scenario has no robot"
    ; "no robots"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5, until = 3.0 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: reference.turn_rate: the last piece must have no `until` (it holds to the end)"
    ; "a reference schedule whose last piece ends"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [follower_gains]
        eta2 = -0.01

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: follower_gains.eta2: must be >= 0 (got -0.01)"
    ; "a negative adaptation rate"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [leader_gains]
        eta3 = -1.0

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: leader_gains.eta3: must be >= 0 (got -1)"
    ; "a negative robust gain rate of the leader"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [rbf]
        centre_min = 6.0
        centre_max = 5.0

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: rbf.centre_min: must be <= rbf.centre_max (got 6)"
    ; "rbf centres in the wrong order"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [plant.load_change]
        at = -1.0

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: plant.load_change.at: must be >= 0 (got -1)"
    ; "a load change before the start"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 2e9, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 0: pose: (2000000000, 0) is 2e9 m from the origin, beyond the sanity bound of 1e9 m (plant.sanity.max_distance)"
    ; "a robot beyond the sanity distance"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 1e20 }
    "#},
    "bad.toml: robot 0: pose.theta_deg: must be within ±36000 deg, 100 turns (got 1e20)"
    ; "an initial heading of a billion turns"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 0
        separation = 1e300
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: separation: must be in (0, 1e9] m, the sanity bound plant.sanity.max_distance (got 1e300)"
    ; "a separation beyond the sanity distance"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 0
        separation = -2.0
        bearing_deg = 120.0
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: separation: must be in (0, 1e9] m, the sanity bound plant.sanity.max_distance (got -2)"
    ; "a negative separation"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1.0
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }

        [[robots]]
        id = 1
        leader = 0
        separation = 2.0
        bearing_deg = -1e6
        pose = { x = -1.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: robot 1: bearing_deg: must be within ±36000 deg, 100 turns (got -1000000)"
    ; "a bearing of thousands of turns"
)]
#[test_case(
    indoc! {r#"
        name = "t"
        duration = 1e13
        [reference]
        mode = "turn-rate"
        speed = [{ value = 5.0 }]
        turn_rate = [{ value = 0.5 }]

        [[robots]]
        id = 0
        pose = { x = 0.0, y = 0.0, theta_deg = 0.0 }
    "#},
    "bad.toml: duration: must be at most 2^53 steps (beyond, t_k = k h can no longer tell ticks apart) (got 10000000000000)"
    ; "more steps than an f64 can count"
)]
fn every_validation_rule_has_its_message(text: &str, want: &str) {
    assert_eq!(error_of(text), want);
}

#[test]
fn unknown_fields_are_denied_with_their_name_and_line() {
    let text = format!(
        "{HEAD}{}",
        LEADER.replace("id = 0", "id = 0\nseperation = 2.0")
    );
    let e = error_of(&text);
    assert!(
        e.starts_with("bad.toml: robots[0].seperation: unknown field `seperation`"),
        "{e}"
    );
    assert!(e.contains("(at line 11, column 1)"), "{e}");
    let e = error_of(&format!(
        "{}{LEADER}",
        HEAD.replace("duration", "durration")
    ));
    assert!(e.contains("unknown field `durration`"), "{e}");
}

#[test]
fn a_missing_file_names_the_built_in_scenarios() {
    let e = Scenario::load("no/such/file.toml").unwrap_err().to_string();
    assert!(
        e.starts_with("no/such/file.toml: cannot read the file"),
        "{e}"
    );
    assert!(
        e.contains("built-in: wedge-s-curve, wedge-right-angle"),
        "{e}"
    );
}

/// Issue 19: a scenario is bounded before it costs anything. Each limit of
/// `scenario::limits` (bytes of the file, robots, bytes of a string) and the bus's robots for
/// `spawn` is refused at once (well under a second: before the text is read, or parsed, or
/// checked further), with exit 2 and a message naming the file, the limit and the value.
mod limits {
    use std::time::{Duration, Instant};

    use formation_tests::{orchestrator, scratch_dir, sim_name};

    use super::{follower, HEAD, LEADER};

    /// A scenario of `robots` robots: robot 0 and its followers, every one valid.
    fn robots(robots: u32) -> String {
        let mut text = format!("{HEAD}{LEADER}");
        (1..robots).for_each(|id| text.push_str(&follower(id, 0)));
        text
    }

    /// Runs `orchestrator VERB --scenario FILE` on `text` written to `FILE` (FILE itself when
    /// `text` is `None`); checks exit 2, the time, and that the last line names the file and
    /// holds every one of `want`.
    fn refused(test: &str, verb: &str, text: Option<&str>, file: Option<&str>, want: &[&str]) {
        let dir = scratch_dir(&format!("scenario-limits/{test}"));
        let path = match file {
            Some(f) => f.to_string(),
            None => dir.join("scenario.toml").display().to_string(),
        };
        if let Some(t) = text {
            std::fs::write(&path, t).unwrap();
        }
        let out = dir.join("out").display().to_string();
        let sim = sim_name(&format!("limits-{test}"));
        let mut args = vec![verb, "--scenario", &path, "--out", &out];
        if verb == "spawn" {
            // The bus of 64 robot ids (the default of a small scenario), whatever the scenario:
            // a larger one would be sized for it, and run.
            args.extend(["--sim", &sim, "--max-robots", "64"]);
        }
        let started = Instant::now();
        let o = orchestrator(&args);
        let took = started.elapsed();
        assert_eq!(o.code(), Some(2), "{test}: {}", o.stderr);
        assert!(
            took < Duration::from_secs(2),
            "{test}: refused after {took:?}, not at once"
        );
        let last = o.stderr.lines().last().unwrap_or("");
        assert!(
            last.starts_with(&format!("error: {path}: ")),
            "{test}: the message names the file: {last}"
        );
        assert!(!last.contains("command line"), "{test}: {last}");
        for w in want {
            assert!(last.contains(w), "{test}: the message says {w:?}: {last}");
        }
        assert!(!dir.join("out").exists(), "{test}: nothing written");
    }

    #[test]
    fn a_file_beyond_4_mib_is_refused_unread() {
        // 100,000 robots, 12 MB: once parsed for 5 s and 398 MB.
        let text = robots(100_000);
        assert!(text.len() > 10 << 20);
        let bytes = text.len().to_string();
        refused(
            "file-size",
            "simulate",
            Some(&text),
            None,
            &[
                "the scenario is",
                &bytes,
                "more than the 4194304 bytes (4 MiB)",
            ],
        );
        // A device that says it is empty reads only up to the limit.
        refused(
            "device",
            "simulate",
            None,
            Some("/dev/zero"),
            &["more than the 4194304 bytes (4 MiB)"],
        );
    }

    #[test]
    fn more_robots_than_a_scenario_holds_are_refused() {
        let text = robots(10_001);
        assert!(text.len() < 4 << 20, "under the size limit");
        refused(
            "robots",
            "simulate",
            Some(&text),
            None,
            &["robots: 10001 robots, more than the 10000 (ids 0 to 9999) a scenario may hold"],
        );
    }

    #[test]
    fn spawn_refuses_more_robots_than_the_bus_holds_naming_the_file() {
        // Valid for `simulate`; `spawn` once said `command line: ...` of it.
        refused(
            "bus",
            "spawn",
            Some(&robots(4096)),
            None,
            &["robots: 4096 robots, more than the 64 (ids 0 to 63) this co-simulation holds (spawn --max-robots, up to 10,000)"],
        );
        let text = format!("{HEAD}{LEADER}{}", follower(100, 0));
        refused(
            "bus-id",
            "spawn",
            Some(&text),
            None,
            &["robot 100: id is above the bus limit", "ids 0 to 63"],
        );
    }

    #[test]
    fn a_string_beyond_its_limit_is_refused_naming_its_key() {
        let long = "x".repeat(1 << 20);
        let text = format!(
            "{}{LEADER}",
            HEAD.replace("name = \"t\"", &format!("name = \"{long}\""))
        );
        refused(
            "name",
            "simulate",
            Some(&text),
            None,
            &["name: 1048576 bytes long, more than the 256 bytes allowed"],
        );
        let word = "y".repeat(5000);
        let text = format!("{HEAD}{}agent = {{ command = [\"{word}\"] }}\n", LEADER);
        refused(
            "command",
            "spawn",
            Some(&text),
            None,
            &["robot 0: agent.command[0]: 5000 bytes long, more than the 4096 bytes allowed"],
        );
        let text = format!("{HEAD}{}controller = \"{}\"\n", LEADER, "z".repeat(300));
        refused(
            "law",
            "simulate",
            Some(&text),
            None,
            &["robot 0: controller: 300 bytes long, more than the 256 bytes allowed"],
        );
    }

    #[test]
    fn a_cut_log_is_named_by_its_file_not_the_command_line() {
        let dir = scratch_dir("scenario-limits/cut-log");
        let out = dir.join("out");
        let o = orchestrator(&[
            "simulate",
            "--duration",
            "0.01",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.success());
        let log = out.join("trajectory.csv");
        let text = std::fs::read(&log).unwrap();
        std::fs::write(&log, &text[..text.len() - 20]).unwrap();
        let o = orchestrator(&["view", &out.display().to_string()]);
        assert_eq!(o.code(), Some(2), "{}", o.stderr);
        let want = format!("error: {}: line ", log.display());
        assert!(o.stderr.contains(&want), "{}", o.stderr);
        assert!(!o.stderr.contains("command line"), "{}", o.stderr);
        let o = orchestrator(&["plot", &out.display().to_string()]);
        assert_eq!(o.code(), Some(1), "{}", o.stderr);
        assert!(o.stderr.contains(&want), "{}", o.stderr);
    }
}

/// `[[groups]]`: robots 0 (the leader), 1 and 2 (its followers), and the groups in `groups`.
fn grouped(groups: &str) -> String {
    format!("{HEAD}{LEADER}{}{}{groups}", follower(1, 0), follower(2, 0))
}

/// Each rule of `[[groups]]` beside the message it must produce.
#[test_case(
    "[[groups]]\nrobots = [1, 7]\n",
    "bad.toml: groups[0] (robots 1, 7): robot 7 is not a robot of the scenario (robots: 0, 1, 2)"
    ; "an unknown robot"
)]
#[test_case(
    "[[groups]]\nrobots = [1]\n[[groups]]\nrobots = [0, 1]\n",
    "bad.toml: groups[1] (robots 0, 1): robot 1 is in groups[0] already (a robot runs in one process)"
    ; "a robot in two groups"
)]
#[test_case(
    "[[groups]]\nrobots = [1, 1]\n",
    "bad.toml: groups[0] (robots 1, 1): robot 1 is named twice"
    ; "a robot named twice in a group"
)]
#[test_case(
    "[[groups]]\nrobots = [0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0]\n",
    "bad.toml: groups[0] (robots 0, 1, 0, 1, 0, 1, 0, 1, ... (11 in all)): robot 0 is named twice"
    ; "a long group shown by its first eight robots"
)]
#[test_case(
    "[[groups]]\nrobots = []\n",
    "bad.toml: groups[0] (no robots): a group needs `robots = [ID, ...]`, at least one"
    ; "an empty group"
)]
#[test_case(
    "[[groups]]\nrobots = [1, 2]\nagent = { program = \"paper\" }\n",
    "bad.toml: groups[0] (robots 1, 2): `agent` names only `program = \"paper\"`, a program of another host; a group runs on the plant's host: give it `command = [...]` (a robot on another host runs alone)"
    ; "a group of another host's program"
)]
#[test_case(
    "[[groups]]\nrobots = [1, 2]\nagent = { command = [\"\"] }\n",
    "bad.toml: groups[0] (robots 1, 2): `agent.command` needs a program (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"])"
    ; "a group's command without a program"
)]
#[test_case(
    "[[groups]]\nrobots = [1, 2]\nagent = { command = [\"python3\", \"-m\", \"formation_agent.paper_group\"] }\n",
    "bad.toml: groups[0] (robots 1, 2): robot 2 names an `agent` of its own, another than the group's (`python3 -m formation_agent.paper_group`): the group's process runs it; leave its `agent` out, or take it out of the group"
    ; "a member with another agent than its group's"
)]
#[test_case(
    "[[groups]]\nrobots = [0, 2]\n",
    "bad.toml: groups[0] (robots 0, 2): robot 2 names an `agent` of its own, another than the group's (the built-in agent): the group's process runs it; leave its `agent` out, or take it out of the group"
    ; "a member with an agent in a group of the built-in agent"
)]
#[test_case(
    "[[groups]]\nrobots = [1]\nseparation = 2.0\n",
    "bad.toml: groups[0].separation: unknown field `separation`, expected `robots` or `agent` (at line 27, column 1)"
    ; "an unknown key of a group"
)]
fn every_group_rule_has_its_message(groups: &str, want: &str) {
    // Robot 2 runs a program of its own (the cases that need it say so).
    let text = grouped(groups).replace(
        "[[robots]]\nid = 2\n",
        "[[robots]]\nid = 2\nagent = { command = [\"my-agent\"] }\n",
    );
    assert_eq!(error_of(&text), want);
}

#[test]
fn a_groups_program_becomes_its_robots_agent_and_reads_back() {
    let text = grouped(
        "[[groups]]\nrobots = [2, 1]\nagent = { command = [\"python3\", \"-m\", \"formation_agent.paper_group\"] }\n[[groups]]\nrobots = [0]\n",
    );
    let s = Scenario::from_toml(&text, "good.toml").unwrap();
    let command = |id: u32| {
        s.robot(id)
            .and_then(|r| r.agent.as_ref())
            .map(|a| a.command.join(" "))
    };
    assert_eq!(
        command(1).as_deref(),
        Some("python3 -m formation_agent.paper_group")
    );
    assert_eq!(command(2), command(1));
    assert_eq!(command(0), None, "the built-in agent");
    assert_eq!(s.group_of(1).map(|(i, _)| i), Some(0));
    assert_eq!(s.group_of(0).map(|(i, _)| i), Some(1));
    // The resolved text (each member's agent the group's) reads back to the same scenario.
    assert_eq!(Scenario::from_toml(&s.to_toml(), "again").unwrap(), s);
    // A member whose law only its own program knows is the program's to check.
    let own_law = text.replace(
        "[[robots]]\nid = 1\n",
        "[[robots]]\nid = 1\ncontroller = { law = \"mine\", k = 1.0 }\n",
    );
    assert!(Scenario::from_toml(&own_law, "good.toml").is_ok());
}
