//! Hostile numbers (issue 15): no number from a flag, a file or the bus can break or silently
//! corrupt a run. Real `simulate` and `spawn` runs with random flag values and mutated
//! scenarios (proptest, seeded and printed) never panic, never hang, exit only 0, 1 or 2 and
//! leave nothing on the bus; every sleep and wait gives way to Ctrl-C and SIGTERM; every failed
//! write names its file.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use formation_tests::{
    bus_leftovers, children_of, deadline_after, orchestrator_command, orchestrator_within,
    process_alive, wait_until, Run, SLICE, STOP_GRACE,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

use crate::robustness::{base_text, numeric_values, replacement};

/// The seed of this binary's process-level property tests: `HOSTILE_SEED`, or the clock;
/// printed so that a failing run can be repeated.
fn seed(test: &str) -> u64 {
    let seed = std::env::var("HOSTILE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        });
    eprintln!("{test}: proptest seed {seed} (repeat with HOSTILE_SEED={seed})");
    seed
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
/// but `duration` and `step`, which alone decide how long a valid run is: the parsing proptests
/// of `robustness` replace those too); returns its path, if the case has one.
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

/// Runs the cases of `strategy` with `test`, 'cases' of them, seeded.
fn run_cases(
    test: &str,
    cases: u32,
    strategy: impl Strategy<Value = Case>,
    run: impl Fn(usize, &Case) -> Result<(), TestCaseError>,
) {
    let config = Config {
        cases,
        rng_seed: RngSeed::Fixed(seed(test)),
        failure_persistence: None,
        // Each shrink step is a real run: a few, to name a smaller case without taking long.
        max_shrink_iters: 8,
        ..Config::default()
    };
    let counter = AtomicUsize::new(0);
    let result = TestRunner::new(config).run(&strategy, |case| {
        let i = counter.fetch_add(1, Ordering::SeqCst);
        eprintln!("{test} case {i}: {case:?}");
        run(i, &case)
    });
    if let Err(e) = result {
        panic!("{test}: {e}");
    }
}

#[test]
fn simulate_with_hostile_flags_and_scenarios_never_panics_or_hangs() {
    let strategy = case("simulate", 12);
    run_cases("simulate", 48, strategy, |i, case| {
        let run = Run::simulate(&format!("hostile-simulate/{i}"));
        let mut args = vec!["simulate".to_string(), "--out".into()];
        args.push(run.dir().join("out").to_str().unwrap().into());
        if let Some(file) = scenario_file(case, run.dir()) {
            args.push(format!("--scenario={file}"));
        }
        args.extend(case.flags.iter().cloned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        // A valid run is paced to at most its duration; starting and writing take the rest.
        let out = orchestrator_within(
            &args,
            deadline_after(paced(&case.flags) + Duration::from_secs(10)),
        );
        check_end(out.code(), &out.stderr)
    });
}

#[test]
fn spawn_with_hostile_flags_and_scenarios_never_panics_hangs_or_leaves_anything() {
    let strategy = case("spawn", 6);
    run_cases("spawn", 24, strategy, |i, case| {
        let mut run = Run::spawn(&format!("hostile-spawn/{i}")).unchecked();
        if let Some(file) = scenario_file(case, run.dir()) {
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
        Ok(())
    });
}

/// Out-of-range paces once panicked (`1e-300`: a `Duration` overflow) or slept for ages per
/// tick (`1e-10`); they are refused by name.
#[test]
fn issue_15_a_pace_out_of_its_range_is_refused_by_name() {
    for verb in ["simulate", "spawn"] {
        for pace in [
            "1e-300", "1e-10", "0", "-1", "nan", "inf", "1e300", "1000.5",
        ] {
            let flag = format!("--realtime={pace}");
            let out = orchestrator_within(&[verb, &flag], deadline_after(Duration::from_secs(5)));
            assert_eq!(out.code(), Some(2), "{verb} {flag}: {}", out.stderr);
            assert!(
                out.stderr.contains("--realtime") && out.stderr.contains("[0.001, 1000]"),
                "{verb} {flag}: {}",
                out.stderr
            );
        }
    }
}

/// The slowest pace waits a second per tick of 1 ms: Ctrl-C and SIGTERM still end the run
/// within a sleep slice, in both verbs (with a margin for a loaded machine), exit 130.
#[test]
fn issue_15_a_slow_pace_gives_way_to_ctrl_c_and_sigterm() {
    for (i, signal) in [libc::SIGINT, libc::SIGTERM].into_iter().enumerate() {
        let name = format!("hostile-slow/simulate-{i}");
        let mut bg = Run::simulate(&name)
            .duration(60.0)
            .realtime(0.001)
            .unchecked()
            .start();
        let log = bg.out().join("trajectory.csv");
        wait_until("the slow run's log", Duration::from_secs(20), || {
            log.exists().then_some(())
        });
        std::thread::sleep(Duration::from_millis(300));
        bg.signal(signal);
        let o = bg.wait(deadline_after(SLICE));
        assert_eq!(o.code(), Some(130), "signal {signal}");
        assert!(o.stderr.contains("interrupted after tick"), "{}", o.stderr);

        let name = format!("hostile-slow/spawn-{i}");
        let mut bg = Run::spawn(&name)
            .duration(60.0)
            .realtime(0.001)
            .unchecked()
            .start();
        let kids = bg.wait_for_children();
        std::thread::sleep(Duration::from_millis(300));
        bg.signal(signal);
        // The orchestrator stops the plant (which flushes the log and tells the agents) within
        // its grace.
        let o = bg.wait(deadline_after(STOP_GRACE));
        assert_eq!(o.code(), Some(130), "signal {signal}: {}", o.stderr);
        for (pid, name) in &kids {
            assert!(!process_alive(*pid), "{name} (pid {pid}) outlived the run");
        }
        assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
    }
}

/// `add-follower` waits for its answer; Ctrl-C ends that wait (exit 130), and SIGTERM ends a
/// joiner still starting (it sleeps in slices) with the rest of the run.
#[test]
fn issue_15_a_tool_waiting_for_its_answer_gives_way_to_ctrl_c() {
    let mut bg = Run::spawn("hostile-tool")
        .robots(3)
        .duration(600.0)
        .realtime(1.0)
        .wait("block")
        .env("FORMATION_JOIN_DELAY_MS", "600000")
        .unchecked()
        .start();
    bg.wait_for_children();
    let mut tool = orchestrator_command(&["add-follower", "--sim", bg.sim(), "--leader", "0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("add-follower starts");
    let pid = bg.pid();
    let joiner = wait_until(
        "the joiner (an agent started with --leader)",
        Duration::from_secs(20),
        || {
            children_of(pid).into_iter().map(|(p, _)| p).find(|p| {
                std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                    .is_ok_and(|c| c.contains("--leader"))
            })
        },
    );
    // SAFETY: kill(2) of the tool this test started.
    unsafe {
        libc::kill(tool.id() as i32, libc::SIGINT);
    }
    let status = wait_until("add-follower to exit", deadline_after(SLICE), || {
        tool.try_wait().unwrap()
    });
    let mut err = String::new();
    std::io::Read::read_to_string(&mut tool.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted while waiting for simulation"),
        "{err}"
    );

    let kids = children_of(pid);
    bg.signal(libc::SIGTERM);
    let o = bg.wait(deadline_after(STOP_GRACE));
    assert_eq!(o.code(), Some(130), "{}", o.stderr);
    assert!(!process_alive(joiner), "the joiner outlived the run");
    for (pid, name) in &kids {
        assert!(!process_alive(*pid), "{name} (pid {pid}) outlived the run");
    }
    assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
}

/// A failed write once said only `error: No space left on device`. Each output in turn is
/// made unwritable (a link to /dev/full, which refuses every write): the run fails (exit 1)
/// naming that file.
#[test]
fn issue_15_a_failed_write_names_its_file() {
    for (verb, file) in [
        ("simulate", "trajectory.csv"),
        ("simulate", "adaptation.csv"),
        ("simulate", "link.csv"),
        ("simulate", "scenario.toml"),
        ("simulate", "summary.json"),
        ("spawn", "plant.toml"),
        ("spawn", "trajectory.csv"),
        ("spawn", "summary.json"),
    ] {
        let name = format!("hostile-write/{verb}-{}", file.replace('.', "-"));
        let run = match verb {
            "simulate" => Run::simulate(&name),
            _ => Run::spawn(&name),
        };
        let out = run.dir().join("out");
        std::fs::create_dir_all(&out).unwrap();
        let path = out.join(file);
        std::os::unix::fs::symlink("/dev/full", &path).unwrap();
        let o = run.duration(0.01).link_delay(1).unchecked().run();
        assert_eq!(o.code(), Some(1), "{verb} {file}: {}", o.stderr);
        let want = format!("cannot write {}: No space left on device", path.display());
        assert!(o.stderr.contains(&want), "{verb} {file}: {}", o.stderr);
    }
}

/// The other commands' numbers are range-checked where they enter too: a robot count or a
/// tick count sizes allocations and runs, and a NaN duration once shortened nothing, silently.
#[test]
fn issue_15_other_commands_refuse_numbers_out_of_range_by_name() {
    for (args, flag) in [
        (&["bench", "--robots", "0"][..], "--robots"),
        (&["bench", "--robots", "3,65"], "--robots"),
        (&["bench", "--ticks", "0"], "--ticks"),
        (&["bench", "--ticks", "18446744073709551615"], "--ticks"),
        (&["bench", "--warmup", "1000000001"], "--warmup"),
        (&["bench", "--repeat", "0"], "--repeat"),
        (&["report", "--duration", "nan"], "--duration"),
        (&["report", "--duration=-1"], "--duration"),
        (&["string-stability", "--robots", "1"], "--robots"),
        (&["string-stability", "--robots", "4294967295"], "--robots"),
        (
            &["add-follower", "--leader", "0", "--timeout", "inf"],
            "--timeout",
        ),
        (&["remove", "--robot", "1", "--timeout", "0"], "--timeout"),
    ] {
        let out = orchestrator_within(args, deadline_after(Duration::from_secs(5)));
        assert_eq!(out.code(), Some(2), "{args:?}: {}", out.stderr);
        assert!(out.stderr.contains(flag), "{args:?}: {}", out.stderr);
    }
}
