//! Bad input never panics and is always named: the property tests of hostile input, in one
//! place with one seeding (see [`config`]). Random and mutated scenario files and command-line
//! values resolved in this process; real `simulate` and `spawn` runs with random flag values
//! (valid ones, and a third of the time one out of its range or no number) and mutated
//! scenarios, which never panic, never hang, exit only 0, 1 or 2 and leave nothing on the bus;
//! and bus messages of a wrong schema, robot or tick sent into a running co-simulation, which
//! the plant logs and does not act on. The hand-picked hostile numbers are in `hostile.rs`.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use formation_tests::{
    agent_of, bus_leftovers, deadline_after, orchestrator_within, reference_rows, resolve_flags,
    ReferenceRun, Run, Scenario, STOP_GRACE,
};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// The resolved s-curve scenario: every key written out.
fn base_text() -> String {
    Scenario::load("wedge-s-curve").unwrap().to_toml()
}

/// Every `key = number` of `text`: (key, start and end of the number).
fn numeric_values(text: &str) -> Vec<(String, usize, usize)> {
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
fn replacement() -> impl Strategy<Value = String> {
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

/// The one configuration of this module's property tests: proptest's seed (a random one, or
/// `PROPTEST_RNG_SEED`), and the failing cases kept beside this file, in
/// robustness.proptest-regressions, and run again first next time. (The default,
/// `SourceParallel`, would keep them in ../proptest-regressions/robustness.txt: it climbs to the
/// first folder with a main.rs, this binary's.) `cases` of them, and at most `shrinks` steps to
/// a smaller failing case.
fn config(cases: u32, shrinks: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        max_shrink_iters: shrinks,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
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
    // In this process, cheap: many cases, shrunk as far as proptest goes.
    #![proptest_config(config(2000, ProptestConfig::default().max_shrink_iters))]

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

/// Values out of a seconds flag's range, and some that are no number.
const BAD_SECONDS: &[&str] = &[
    "0", "-1", "nan", "inf", "-inf", "1e300", "86400.5", "0.0001", "1e-300", "x", "",
];

/// Values out of `--duration`'s range (or not whole steps), and some that are no number; not
/// `inf` nor a long finite duration, which are valid and run as long as they say.
const BAD_DURATIONS: &[&str] = &[
    "0", "-1", "-0", "nan", "-inf", "0.0205", "1e300", "1e13", "5e-324", "-1e308", "x", "",
];

/// Values out of `--realtime`'s range, and some that are no number.
const BAD_PACES: &[&str] = &[
    "0", "-1", "nan", "inf", "1e-300", "1e-10", "0.0001", "1e300", "1000.5",
];

/// Any number-ish text a flag may be given.
fn any_number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|f| f.to_string()),
        any::<i64>().prop_map(|i| i.to_string()),
        any::<u64>().prop_map(|u| u.to_string()),
        prop::sample::select(vec![
            "0", "-0", "nan", "inf", "1e308", "-1e-308", "5e-324", "x"
        ])
        .prop_map(str::to_string),
    ]
}

/// One run: its flags (each `--flag=value`) and, maybe, one number of the scenario replaced.
#[derive(Clone, Debug)]
struct Case {
    flags: Vec<String>,
    mutation: Option<(prop::sample::Index, String)>,
}

/// A valid value of each flag a run of `verb` takes (a run of 20 ms at most, paced to at most
/// 20 ms), as `(flag, value)`; a flag may be left out.
fn valid_flags(
    verb: &'static str,
    max_robots: u32,
) -> impl Strategy<Value = Vec<(&'static str, String)>> {
    // Only spawn takes timeouts and a wait mode.
    let spawn = verb == "spawn";
    (
        prop::sample::select(vec!["0.02", "0.01", "0.005", "0.001"]),
        prop::option::of(prop::sample::select(vec!["1", "7.5", "1000"])),
        prop::option::of((
            1..=max_robots,
            prop::sample::select(vec!["wedge", "column", "tree"]),
            prop::option::of(0.5f64..5.0),
        )),
        prop::option::weighted(0.3, 0u64..40),
        prop::option::weighted(0.3, 0.0f64..=1.0),
        prop::option::weighted(0.3, any::<u32>()),
        prop::option::of(0.3f64..4.0),
        prop::option::of(0.3f64..4.0),
        prop::option::of(prop::sample::select(vec![
            "block",
            "spin",
            "auto",
            "spin-nap:100",
        ])),
    )
        .prop_map(
            move |(duration, pace, formation, delay, drop, seed, tick, startup, wait)| {
                let mut f = vec![("--duration", duration.to_string())];
                f.extend(pace.map(|p| ("--realtime", p.to_string())));
                if let Some((n, shape, spacing)) = formation {
                    f.push(("--robots", n.to_string()));
                    f.push(("--formation", shape.to_string()));
                    f.extend(spacing.map(|l| ("--spacing", format!("{l:.3}"))));
                }
                f.extend(delay.map(|d| ("--link-delay", d.to_string())));
                f.extend(drop.map(|p| ("--link-drop", format!("{p:.3}"))));
                f.extend(seed.map(|s| ("--seed", s.to_string())));
                if spawn {
                    f.extend(tick.map(|t| ("--tick-timeout", format!("{t:.3}"))));
                    f.extend(startup.map(|t| ("--startup-timeout", format!("{t:.3}"))));
                    f.extend(wait.map(|w| ("--wait", w.to_string())));
                }
                f
            },
        )
}

/// A hostile value for one flag of `verb`: `(flag, value)`, the value out of the flag's range or
/// no number at all.
fn hostile_flag(verb: &'static str) -> impl Strategy<Value = (&'static str, String)> {
    let mut flags = vec![
        "--duration",
        "--realtime",
        "--robots",
        "--spacing",
        "--link-delay",
        "--link-drop",
        "--seed",
    ];
    if verb == "spawn" {
        flags.extend(["--tick-timeout", "--startup-timeout", "--wait"]);
    }
    (
        prop::sample::select(flags),
        any_number(),
        any::<prop::sample::Index>(),
    )
        .prop_map(|(flag, number, pick)| {
            let value = match flag {
                "--tick-timeout" | "--startup-timeout" => pick.get(BAD_SECONDS).to_string(),
                "--realtime" => pick.get(BAD_PACES).to_string(),
                "--duration" => pick.get(BAD_DURATIONS).to_string(),
                "--wait" => pick.get(&["fast", "spin-nap:x", "", "auto "]).to_string(),
                _ => number,
            };
            (flag, value)
        })
}

/// A case of `verb`: valid flags, then (a third of the time) one of them given a hostile value, and
/// (as often) one number of the scenario replaced, so that about half the cases run and
/// the rest are refused.
fn case(verb: &'static str, max_robots: u32) -> impl Strategy<Value = Case> {
    (
        valid_flags(verb, max_robots),
        prop::option::weighted(0.35, hostile_flag(verb)),
        prop::option::weighted(0.35, (any::<prop::sample::Index>(), replacement())),
        any::<(bool, bool)>(),
    )
        .prop_map(|(mut flags, hostile, mutation, (no_nn, no_load))| {
            if let Some((flag, value)) = hostile {
                flags.retain(|(f, _)| *f != flag);
                flags.push((flag, value));
            }
            let mut flags: Vec<String> =
                flags.into_iter().map(|(f, v)| format!("{f}={v}")).collect();
            if no_nn {
                flags.push("--no-nn".into());
            }
            if no_load {
                flags.push("--no-load-change".into());
            }
            Case { flags, mutation }
        })
}

/// Writes the scenario of `case` into `dir` (a copy of the s-curve with one number replaced, any
/// but `duration` and `step`, which alone decide how long a valid run is: the parsing property
/// tests above replace those too); returns its path, if the case has one.
fn scenario_file(case: &Case, dir: &Path) -> Option<String> {
    let (pick, new) = case.mutation.as_ref()?;
    let text = base_text();
    let values: Vec<_> = numeric_values(&text)
        .into_iter()
        .filter(|(k, _, _)| k != "duration" && k != "step")
        .collect();
    let (key, start, end) = &values[pick.index(values.len())];
    eprintln!("scenario: `{key}` = {new}");
    let path = dir.join("mutated.toml");
    std::fs::write(&path, format!("{}{new}{}", &text[..*start], &text[*end..])).unwrap();
    Some(path.to_str().unwrap().to_string())
}

/// The value of `--flag=` in `flags`, if given.
fn flag<'a>(flags: &'a [String], name: &str) -> Option<&'a str> {
    let prefix = format!("{name}=");
    flags.iter().find_map(|f| f.strip_prefix(&prefix))
}

/// A configured number of seconds (a timeout) if the flag has a valid one.
fn configured(flags: &[String], name: &str) -> Option<Duration> {
    flag(flags, name).and_then(|v| bus_types::time::parse_seconds(v).ok())
}

/// The wall time a valid run of `flags` is paced to: its duration over its pace.
fn paced(flags: &[String]) -> Duration {
    let duration: f64 = flag(flags, "--duration")
        .and_then(|d| d.parse().ok())
        .unwrap_or(0.0);
    let pace: f64 = flag(flags, "--realtime")
        .and_then(|r| r.parse().ok())
        .unwrap_or(0.0);
    if (1e-3..=1e3).contains(&pace) && (0.0..=1.0).contains(&duration) {
        Duration::from_secs_f64(duration / pace)
    } else {
        Duration::ZERO
    }
}

/// What every case must end as: exit 0, 1 or 2 (never a panic's 101, never 130: no one
/// interrupted it), no panic message of any of its processes.
fn check_end(code: Option<i32>, stderr: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        matches!(code, Some(0..=2)),
        "exit {code:?} (only 0, 1 or 2 allowed); stderr:\n{stderr}"
    );
    prop_assert!(
        !stderr.contains("panicked"),
        "a process panicked:\n{stderr}"
    );
    prop_assert!(!stderr.contains("code 101"), "a child panicked:\n{stderr}");
    Ok(())
}

/// A number for each real run of a property test, naming its scratch directory.
fn next_case(test: &str, case: &Case) -> usize {
    static CASES: AtomicUsize = AtomicUsize::new(0);
    let i = CASES.fetch_add(1, Ordering::SeqCst);
    eprintln!("{test} case {i}: {case:?}");
    i
}

// Real runs: each case is a process (or five), and each shrink step one more; a few steps name
// a smaller case without taking long. The cases kept in robustness.proptest-regressions run
// first, besides these (4 now, as many real runs more).
proptest! {
    #![proptest_config(config(44, 8))]

    /// `simulate` with random flag values (a third of them hostile) and, maybe, a mutated
    /// scenario: never a panic, never a hang, exit 0, 1 or 2.
    #[test]
    fn simulate_with_hostile_flags_and_scenarios_never_panics_or_hangs(case in case("simulate", 12)) {
        let i = next_case("simulate", &case);
        let run = Run::simulate(&format!("hostile-simulate/{i}"));
        let mut args = vec!["simulate".to_string(), "--out".into()];
        args.push(run.dir().join("out").to_str().unwrap().into());
        if let Some(file) = scenario_file(&case, run.dir()) {
            args.push(format!("--scenario={file}"));
        }
        args.extend(case.flags.iter().cloned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        // A valid run is paced to at most its duration; starting and writing take the rest.
        let out = orchestrator_within(
            &args,
            deadline_after(paced(&case.flags) + Duration::from_secs(10)),
        );
        check_end(out.code(), &out.stderr)?;
    }
}

proptest! {
    #![proptest_config(config(20, 8))]

    /// `spawn` with random flag values (a third of them hostile) and, maybe, a mutated
    /// scenario: never a panic, never a hang, exit 0, 1 or 2, nothing left on the bus.
    #[test]
    fn spawn_with_hostile_flags_and_scenarios_never_panics_hangs_or_leaves_anything(case in case("spawn", 6)) {
        let i = next_case("spawn", &case);
        let mut run = Run::spawn(&format!("hostile-spawn/{i}")).unchecked();
        if let Some(file) = scenario_file(&case, run.dir()) {
            run = run.arg("--scenario", file);
        }
        for f in &case.flags {
            run = run.flag(f);
        }
        let sim = run.sim_name().to_string();
        // The longest a run of these flags may take without hanging: everyone up within the
        // startup timeout, each tick answered within the tick timeout, the run paced to its
        // duration, and the stop's grace.
        let startup =
            configured(&case.flags, "--startup-timeout").unwrap_or(Duration::from_secs(30));
        let tick = configured(&case.flags, "--tick-timeout").unwrap_or(Duration::from_secs(2));
        let limit = deadline_after(startup + tick + paced(&case.flags) + STOP_GRACE);
        let out = run.start().wait(limit);
        check_end(out.code(), &out.stderr)?;
        prop_assert_eq!(bus_leftovers(&sim), Vec::<String>::new(), "left on the bus");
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
        let k = f.user_header().tick;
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
        formation_tests::send_command(&tx, all[sent % all.len()]);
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
