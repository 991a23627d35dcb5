//! Every scenario validation rule, each bad scenario beside the message it must produce.

use formation_tests::Scenario;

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
    assert_eq!(s.robots[1].controller.as_deref(), Some("paper"));
    // The resolved text reads back to the same scenario.
    assert_eq!(Scenario::from_toml(&s.to_toml(), "again").unwrap(), s);
}

#[test]
fn every_validation_rule_has_its_message() {
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "an unknown leader id",
            format!("{HEAD}{LEADER}{}", follower(1, 7)),
            "bad.toml: robot 1: leader 7 is not a robot (robots: 0, 1)",
        ),
        (
            "a duplicate robot id",
            format!("{HEAD}{LEADER}{LEADER}"),
            "bad.toml: robots: robot id 0 appears more than once",
        ),
        (
            "a robot following itself",
            format!("{HEAD}{LEADER}{}", follower(1, 1)),
            "bad.toml: robot 1: a robot cannot follow itself (leader = 1)",
        ),
        (
            "a cycle in the leader graph",
            format!("{HEAD}{LEADER}{}{}", follower(1, 2), follower(2, 1)),
            "bad.toml: robots: the leader graph has a cycle: 1 -> 2 -> 1",
        ),
        (
            "no leader-less robot",
            format!("{HEAD}{}{}", follower(1, 2), follower(2, 1)),
            "bad.toml: robots: every robot has a leader, so none tracks the reference (leave `leader` out of one)",
        ),
        (
            "h <= 0",
            format!("{}{LEADER}", HEAD.replace("duration = 1.0", "duration = 1.0\nstep = 0.0")),
            "bad.toml: step: must be > 0 (got 0)",
        ),
        (
            "h not dividing the duration",
            format!("{}{LEADER}", HEAD.replace("duration = 1.0", "duration = 1.0\nstep = 0.3")),
            "bad.toml: step: 0.3 s does not divide duration 1 s into whole ticks",
        ),
        (
            "a non-finite number",
            format!("{HEAD}{}", LEADER.replace("x = 0.0", "x = nan")),
            "bad.toml: robots[0].pose.x: must be a finite number (got NaN)",
        ),
        (
            "an infinite gain",
            format!("{HEAD}[leader_gains]\nk1 = inf\n{LEADER}"),
            "bad.toml: leader_gains.k1: must be a finite number (got inf)",
        ),
        (
            "a follower without separation",
            format!("{HEAD}{LEADER}{}", follower(1, 0).replace("separation = 2.0\n", "")),
            "bad.toml: robot 1: a follower needs `separation`",
        ),
        (
            "a bearing on a leader",
            format!("{HEAD}{}", LEADER.replace("id = 0", "id = 0\nbearing_deg = 10.0")),
            "bad.toml: robot 0: `bearing_deg` is set but the robot has no `leader`",
        ),
        (
            "an unknown controller",
            format!("{HEAD}{}", LEADER.replace("id = 0", "id = 0\ncontroller = \"pid\"")),
            "bad.toml: robot 0: unknown controller `pid` (known: paper, paper-no-nn)",
        ),
        (
            "no robots",
            HEAD.replace("duration = 1.0", "duration = 1.0\nrobots = []"),
            "bad.toml: robots: the scenario has no robot",
        ),
        (
            "a reference schedule whose last piece ends",
            format!("{}{LEADER}", HEAD.replace("turn_rate = [{ value = 0.5 }]", "turn_rate = [{ value = 0.5, until = 3.0 }]")),
            "bad.toml: reference.turn_rate: the last piece must have no `until` (it holds to the end)",
        ),
    ];
    for (case, text, want) in &cases {
        assert_eq!(&error_of(text), want, "case: {case}");
    }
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
