//! Bad input never panics and is always named: random and mutated scenario files and
//! command-line values (proptest), and bus messages of a wrong schema, robot or tick sent into a
//! running co-simulation, which the plant logs and does not act on.

use std::time::Duration;

use formation_tests::{
    agent_of, bus_leftovers, reference_rows, resolve_flags, ReferenceRun, Run, Scenario,
};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// The resolved s-curve scenario: every key written out.
pub(crate) fn base_text() -> String {
    Scenario::load("wedge-s-curve").unwrap().to_toml()
}

/// Every `key = number` of `text`: (key, start and end of the number).
pub(crate) fn numeric_values(text: &str) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let b = text.as_bytes();
    let mut i = 0;
    while let Some(off) = text[i..].find(" = ") {
        let eq = i + off;
        let key_start = text[..eq]
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .map_or(0, |p| p + 1);
        let v = eq + 3;
        let mut end = v;
        while end < b.len() && (b[end].is_ascii_digit() || b".-+eE".contains(&b[end])) {
            end += 1;
        }
        if end > v && key_start < eq {
            out.push((text[key_start..eq].to_string(), v, end));
        }
        i = v;
    }
    out
}

/// A replacement for a number: any float (NaN and infinities too), any integer, or a value of
/// another type.
pub(crate) fn replacement() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|f| match f {
            f if f.is_nan() => "nan".to_string(),
            f if f == f64::INFINITY => "inf".to_string(),
            f if f == f64::NEG_INFINITY => "-inf".to_string(),
            f => format!("{f:?}"),
        }),
        any::<i64>().prop_map(|i| i.to_string()),
        any::<u64>().prop_map(|u| u.to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e308".to_string()),
        Just("\"text\"".to_string()),
        Just("true".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
    ]
}

/// A few ticks of an accepted scenario must not panic either (they may stop on a fault).
fn run_a_few_ticks(s: &Scenario) {
    let mut run = ReferenceRun::new(s);
    let mut rows = Vec::new();
    for _ in 0..5 {
        match run.step(&mut rows) {
            Ok(true) => {}
            Ok(false) | Err(_) => break,
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        // Failing cases are kept beside this file, in robustness.proptest-regressions. (The
        // default, `SourceParallel`, would keep them in ../proptest-regressions/robustness.txt:
        // it climbs to the first folder with a main.rs, this binary's.)
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions"
        ))),
        ..ProptestConfig::default()
    })]

    /// One value of a valid scenario replaced: accepted, or refused with the key named.
    #[test]
    fn a_replaced_value_is_accepted_or_refused_by_name(pick in any::<prop::sample::Index>(), new in replacement()) {
        let text = base_text();
        let values = numeric_values(&text);
        let (key, start, end) = &values[pick.index(values.len())];
        let mutated = format!("{}{new}{}", &text[..*start], &text[*end..]);
        match Scenario::from_toml(&mutated, "mutated.toml") {
            Ok(s) => run_a_few_ticks(&s),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.starts_with("mutated.toml: "), "{msg}");
                // The key by its path; inside `reference` (a table tagged by its `mode`) serde
                // knows the table only, and the line says where.
                let table = text[..*start]
                    .lines()
                    .rev()
                    .find(|l| l.starts_with('['))
                    .map_or("", |h| h.trim_matches(['[', ']']).split('.').next().unwrap_or(""));
                let named = msg.contains(key.as_str())
                    || (table == "reference" && msg.contains("reference: ") && msg.contains("(at line "));
                prop_assert!(named, "`{key}` = {new} (in [{table}]): {msg}");
            }
        }
    }

    /// Random damage to the text: never a panic; an error names the file and says what and
    /// where.
    #[test]
    fn damaged_text_never_panics(
        cut in any::<prop::sample::Index>(),
        len in 0usize..40,
        insert in "[ -~\n]{0,12}",
    ) {
        let text = base_text();
        let at = cut.index(text.len());
        let end = (at + len).min(text.len());
        let (at, end) = (
            (0..=at).rev().find(|i| text.is_char_boundary(*i)).unwrap(),
            (end..=text.len()).find(|i| text.is_char_boundary(*i)).unwrap(),
        );
        let mutated = format!("{}{insert}{}", &text[..at], &text[end..]);
        match Scenario::from_toml(&mutated, "damaged.toml") {
            Ok(s) => run_a_few_ticks(&s),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.starts_with("damaged.toml: ") && msg.len() > 16, "{msg}");
            }
        }
    }

    /// Any value of a run flag: accepted, or refused naming the flag (or the scenario field it
    /// sets); never a panic.
    #[test]
    fn any_flag_value_is_accepted_or_refused_by_name(
        flag in prop::sample::select(vec![
            "--duration", "--robots", "--spacing", "--link-delay", "--link-drop", "--seed",
            "--realtime", "--scenario", "--tick-timeout", "--sim", "--wait", "--formation",
            "--law",
        ]),
        value in prop_oneof![
            any::<f64>().prop_map(|f| f.to_string()),
            any::<i64>().prop_map(|i| i.to_string()),
            any::<u64>().prop_map(|u| u.to_string()),
            "[ -~]{0,12}",
        ],
    ) {
        let mut argv = vec![];
        // --spacing and --law need --formation, which needs --robots.
        match flag {
            "--spacing" | "--law" => argv.extend(["--robots", "5", "--formation", "column"]),
            "--formation" => argv.extend(["--robots", "5"]),
            "--robots" => argv.extend(["--formation", "wedge"]),
            _ => {}
        }
        let arg = format!("{flag}={value}");
        argv.push(&arg);
        match resolve_flags("spawn", &argv) {
            Err(msg) => {
                prop_assert!(msg.contains(flag), "{argv:?}: {msg}");
            }
            Ok(resolved) => {
                if let Err(msg) = resolved {
                    let field = flag.trim_start_matches("--");
                    prop_assert!(msg.contains(flag) || msg.contains(field), "{argv:?}: {msg}");
                }
            }
        }
    }
}

#[test]
fn bad_bus_messages_are_logged_and_not_acted_on() {
    use bus_types::codes::CommandKind;
    use bus_types::services::Access;
    use bus_types::{Bus, Command, ServiceNames, SCHEMA_VERSION};

    // Paced, so that the rogue messages land mid-run.
    let mut bg = Run::spawn("rogue")
        .robots(3)
        .duration(2.0)
        .realtime(1.0)
        .start();
    let kids = bg.wait_for_children();
    // Robot 2's own agent: a command that claims its pid passes the owner check and meets the
    // tick check.
    let owner2 = agent_of(&kids, 2);
    let names = ServiceNames::new(bg.sim());
    let bus = Bus::new(names, "rogue").expect("a node on the simulation's bus");
    let commands = bus.commands(Access::Open).expect("the command service");
    let frames = bus
        .measurements(Access::Open)
        .expect("the measurement service");
    let tx = commands.publisher_builder().create().unwrap();
    let rx = frames.subscriber_builder().create().unwrap();
    let pid = std::process::id();
    let mut sent = 0;
    let start = std::time::Instant::now();
    while sent < 60 && start.elapsed() < Duration::from_secs(10) {
        let Some(f) = rx.receive().unwrap() else {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        let k = f.payload().tick;
        let voltages = |robot, schema, tick| Command {
            tick,
            robot,
            kind: CommandKind::Voltages.as_u32(),
            pid: if robot == 2 { owner2 } else { pid },
            schema,
            u_r_v: 1e3,
            u_l_v: -1e3,
            ..Command::default()
        };
        // One a frame, so that none is lost to a full queue while the paced plant waits.
        let all = [
            // Robot 1's voltages from another schema, for this very tick.
            voltages(1, SCHEMA_VERSION + 7, k),
            // A robot that is not in the simulation.
            voltages(40, SCHEMA_VERSION, k),
            // A robot id beyond the frame.
            voltages(4000, SCHEMA_VERSION, k),
            // Robot 2's voltages for a tick far ahead, claiming its agent's pid.
            voltages(2, SCHEMA_VERSION, k + 10_000),
            // A hello of another schema, and an unknown kind.
            Command {
                kind: CommandKind::Hello.as_u32(),
                robot: 7,
                pid,
                schema: 0,
                ..Command::default()
            },
            Command {
                kind: 99,
                robot: 0,
                pid,
                schema: SCHEMA_VERSION,
                ..Command::default()
            },
        ];
        tx.send_copy(all[sent % all.len()]).unwrap();
        sent += 1;
    }
    drop((tx, rx, commands, frames, bus));
    // The run is not disturbed: it fails the test unless it exits 0.
    let out = bg.wait(Duration::from_secs(60));
    let err = &out.stderr;
    for why in [
        format!(
            "plant: ignored a command from robot 1 (pid {pid}): it speaks bus schema v{}, the plant v{SCHEMA_VERSION}",
            SCHEMA_VERSION + 7
        ),
        format!("plant: ignored a command from robot 40 (pid {pid}): robot 40 is not in the simulation"),
        format!("plant: ignored a command from robot 4000 (pid {pid}): robot 4000 is not in the simulation"),
        format!("plant: ignored a command from robot 2 (pid {owner2}): it answers tick"),
        format!("plant: ignored a command from robot 7 (pid {pid}): it speaks bus schema v0"),
        format!("plant: ignored a command from robot 0 (pid {pid}): unknown command kind 99"),
    ] {
        assert!(err.contains(&why), "missing `{why}` in:\n{err}");
    }
    // Each reason once, then counted.
    assert_eq!(
        err.matches("robot 40 is not in the simulation").count(),
        1,
        "{err}"
    );
    assert!(err.contains("more such commands"), "{err}");
    // Not acted on: the log is the reference run's, bit for bit.
    assert_eq!(out.rows(), reference_rows("wedge-s-curve", Some(2.0)));
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
    let _ = out.file("summary.json");
}
