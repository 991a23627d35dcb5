//! Hostile numbers, hand-picked: no number from a flag, a file or the bus can break or silently
//! corrupt a run. Paces out of range are refused by name; every sleep and wait gives way to
//! Ctrl-C and SIGTERM; every failed write names its file; the other commands range-check their
//! numbers. (The property tests of random flag values and scenarios, in this process and in
//! real runs, are in `robustness.rs`.)

use std::time::Duration;

use formation_tests::{
    bus_leftovers, children_of, deadline_after, in_timed_sleep, orchestrator_command,
    orchestrator_within, process_alive, wait_for_a_frame, wait_until, Run, SLICE, STARTUP_TIMEOUT,
    STOP_GRACE,
};
/// Out-of-range paces once panicked (`1e-300`: a `Duration` overflow) or slept for ages per
/// tick (`1e-10`); they are refused by name.
#[test]
fn a_pace_out_of_its_range_is_refused_by_name() {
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
fn a_slow_pace_gives_way_to_ctrl_c_and_sigterm() {
    for (i, signal) in [libc::SIGINT, libc::SIGTERM].into_iter().enumerate() {
        let name = format!("hostile-slow/simulate-{i}");
        let mut bg = Run::simulate(&name)
            .duration(60.0)
            .realtime(0.001)
            .unchecked()
            .start();
        let log = bg.out().join("trajectory.csv");
        // In its pace: the log begun, the run asleep between two ticks.
        let pid = bg.pid();
        wait_until(
            "the slow run to sleep in its pace",
            deadline_after(Duration::from_secs(10)),
            || (log.exists() && in_timed_sleep(pid)).then_some(()),
        );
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
        // In its pace: tick 0 is out (every agent's hello within the startup timeout), the next
        // a second away.
        wait_for_a_frame(bg.sim(), deadline_after(STARTUP_TIMEOUT));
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
fn a_tool_waiting_for_its_answer_gives_way_to_ctrl_c() {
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
fn a_failed_write_names_its_file() {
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
fn other_commands_refuse_numbers_out_of_range_by_name() {
    for (args, flag) in [
        (&["bench", "--robots", "0"][..], "--robots"),
        (&["bench", "--robots", "3,10001"], "--robots"),
        (&["bench", "--robots-per-agent", "0"], "--robots-per-agent"),
        (&["spawn", "--max-robots", "0"], "--max-robots"),
        (&["spawn", "--max-robots", "10001"], "--max-robots"),
        (&["spawn", "--robots-per-agent", "0"], "--robots-per-agent"),
        (&["spawn", "--threads", "1025"], "--threads"),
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
