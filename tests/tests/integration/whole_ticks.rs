//! Issue 19: a run cut short inside a write (a full disk, in `simulate` or in the plant; a plant
//! killed with `kill -9`) leaves every log cut back to the last tick all of them hold whole:
//! each parses with the typed reader, they all end at that tick, and the message names it.
//!
//! The full disk is a 200 KiB tmpfs on the run's `--out` (mounted when the tests may, as root),
//! else the logs' simulated disk of that size (`FORMATION_TEST_LOG_DISK_BYTES`).

use std::time::{Duration, Instant};

use formation_tests::{
    assert_whole_ticks, bus_leftovers, deadline_after, exclusive, fault_rng, parse_membership,
    process_alive, read, Finished, Run, SmallDisk, STOP_GRACE,
};
use test_case::test_case;

/// The startup and tick timeouts of the runs here.
const STARTUP_TIMEOUT: f64 = 20.0;
const TICK_TIMEOUT: f64 = 2.0;

/// Checks what a run cut short left in `out`: `trajectory.csv` and `adaptation.csv` (and
/// `link.csv` when kept, with one row per follower) hold ticks 0 to N whole, every other log
/// parses and has no row after N, and the orchestrator's last line names the files and N.
/// Returns N + 1, the ticks kept.
fn assert_one_whole_tick(o: &Finished, robots: u32, link: bool) -> u64 {
    let ids: Vec<u32> = (0..robots).collect();
    let ticks = assert_whole_ticks(&o.path("trajectory.csv"), &ids);
    assert!(ticks > 0, "the run logged ticks before it was cut");
    assert_eq!(
        assert_whole_ticks(&o.path("adaptation.csv"), &ids),
        ticks,
        "adaptation.csv ends at the tick trajectory.csv ends at"
    );
    let mut files = vec!["trajectory.csv", "adaptation.csv"];
    if link {
        assert_eq!(
            assert_whole_ticks(&o.path("link.csv"), &ids[1..]),
            ticks,
            "link.csv ends at the tick trajectory.csv ends at"
        );
        files.push("link.csv");
    }
    let membership = parse_membership(&read(&o.path("membership.csv")))
        .unwrap_or_else(|e| panic!("membership.csv: {e}"));
    assert!(membership.iter().all(|r| r.tick < ticks), "{membership:?}");
    files.push("membership.csv");
    // A summary is whole or absent.
    if let Ok(text) = std::fs::read_to_string(o.path("summary.json")) {
        serde_json::from_str::<serde_json::Value>(&text).expect("summary.json parses");
    }
    let last = o.stderr.lines().last().unwrap_or("");
    let kept = format!(
        "log kept in {}, {} (ticks 0 to {})",
        o.path(files[0]).display(),
        files[1..].join(", "),
        ticks - 1
    );
    assert!(last.contains(&kept), "the message names {kept:?}: {last}");
    ticks
}

#[test_case("simulate", 3; "simulate of 3 robots")]
#[test_case("simulate", 8; "simulate of 8 robots with link.csv")]
#[test_case("spawn", 3; "spawn of 3 robots")]
#[test_case("spawn", 8; "spawn of 8 robots with link.csv")]
fn a_full_disk_cuts_every_log_back_to_one_whole_tick(verb: &str, robots: u32) {
    let name = format!("whole-ticks/full-{verb}-{robots}");
    let run = match verb {
        "simulate" => Run::simulate(&name),
        _ => Run::spawn(&name),
    };
    // Dropped after the run: a failing test's processes are stopped before it is unmounted.
    let disk = SmallDisk::new(&run.dir().join("out"), 200 * 1024);
    let mut run = run
        .robots(robots)
        .formation("wedge")
        .duration(5.0)
        .unchecked();
    if verb == "spawn" {
        run = run
            .startup_timeout(STARTUP_TIMEOUT)
            .tick_timeout(TICK_TIMEOUT);
    }
    let link = robots == 8;
    if link {
        run = run.link_delay(1);
    }
    if let Some((key, value)) = disk.env() {
        run = run.env(key, &value);
    }
    let mut bg = run.start();
    // The disk fills within its first ticks: the start-up, a tick, and the agents' stop.
    let limit =
        deadline_after(Duration::from_secs_f64(STARTUP_TIMEOUT + TICK_TIMEOUT) + STOP_GRACE);
    let o = bg.wait(limit);
    assert_eq!(o.code(), Some(1), "{}", o.stderr);
    assert!(
        o.stderr.contains("No space left on device"),
        "the full disk is named: {}",
        o.stderr
    );
    let ticks = assert_one_whole_tick(&o, robots, link);
    eprintln!(
        "{verb} of {robots} robots on a full disk: ticks 0 to {} kept",
        ticks - 1
    );
    if verb == "spawn" {
        assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
    }
    assert_eq!(disk.dir(), o.out, "the disk is where the run wrote");
}

#[test]
fn kill_9_of_the_plant_leaves_every_log_at_one_whole_tick() {
    // Timed: how fast the run ends after the kill.
    let _alone = exclusive();
    let mut rng = fault_rng("kill -9 of the plant, whole ticks");
    for i in 0..6 {
        let robots = [3, 8][i % 2];
        let link = robots == 8;
        let mut run = Run::spawn(&format!("whole-ticks/kill9-{i}"))
            .robots(robots)
            .formation("wedge")
            .duration(600.0)
            .startup_timeout(STARTUP_TIMEOUT)
            .tick_timeout(TICK_TIMEOUT)
            .unchecked();
        if link {
            run = run.link_delay(1);
        }
        let mut bg = run.start();
        let kids = bg.wait_for_children();
        let plant = kids.iter().find(|(_, c)| c == "plant").expect("a plant").0;
        // Past the first writes of the logs (64 KiB of trajectory.csv: some 100 ticks of 8
        // robots), at a random tick.
        let tick = rng.u64(100..1500);
        bg.wait_for_tick(
            tick,
            deadline_after(Duration::from_secs_f64(STARTUP_TIMEOUT)),
        );
        std::thread::sleep(Duration::from_micros(rng.u64(0..5000)));
        eprintln!("run {i}: {robots} robots, kill -9 of the plant (pid {plant}) past tick {tick}");
        let killed = Instant::now();
        unsafe {
            libc::kill(plant as i32, libc::SIGKILL);
        }
        let o = bg.wait(deadline_after(STOP_GRACE));
        let took = killed.elapsed();
        // Seen at once (the plant is reaped), not after the tick timeout.
        let deadline = deadline_after(Duration::from_secs_f64(TICK_TIMEOUT));
        assert!(took < deadline, "run {i}: ended {took:?} after the kill");
        assert_eq!(o.code(), Some(1), "run {i}");
        assert!(
            o.stderr.contains(&format!(
                "the plant (pid {plant}) was killed by signal 9 (SIGKILL)"
            )),
            "run {i}: {}",
            o.stderr
        );
        let ticks = assert_one_whole_tick(&o, robots, link);
        eprintln!("run {i}: ticks 0 to {} kept", ticks - 1);
        for (pid, name) in &kids {
            assert!(
                !process_alive(*pid),
                "run {i}: {name} (pid {pid}) outlived the run"
            );
        }
        assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
    }
}
