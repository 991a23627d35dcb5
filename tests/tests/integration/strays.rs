//! Issue 15, stray processes: no process that is not the run's own can break or silently
//! corrupt a co-simulation. A second plant or a second agent for a robot started by hand, a
//! flood of bogus messages, many tools at once, and a join the plant drops: each leaves the run
//! to finish with the log of a clean run, and each stray is told why and exits.
//!
//! Every run here is paced (`--realtime`), so that what the test does lands mid-run; every
//! deadline is the run's duration or a configured timeout plus a margin for a loaded machine.

use std::time::{Duration, Instant};

use bus_types::codes::{CommandKind, ControlKind};
use bus_types::services::Access;
use bus_types::{Bus, Command, PlantControl, ServiceNames, SCHEMA_VERSION};
use formation_tests::{
    agent_of, binary, bus_leftovers, children_of, lines_of, memory_kib, orchestrator,
    process_alive, wait_until, Run,
};
use iceoryx2::prelude::PortFactory as _;

/// The plant's bounds on what it logs of ignored commands and control messages
/// (plant/process/src/ignored.rs, `LOGGED_SENDERS` and `LOGGED_CONTROLS`).
const LOGGED_SENDERS: usize = 128;
const LOGGED_CONTROLS: usize = 128;

/// The margin every deadline gets on top of what the run is configured to take.
const MARGIN: Duration = Duration::from_secs(30);

/// `trajectory.csv` of a clean single-process run of the built-in wedge for `duration` s.
fn clean_log(name: &str, duration: f64) -> String {
    Run::simulate(name)
        .duration(duration)
        .run()
        .file("trajectory.csv")
}

/// The pid of the plant among the orchestrator's children.
fn plant_of(kids: &[(u32, String)]) -> u32 {
    kids.iter()
        .find(|(_, c)| c == "plant")
        .map(|(p, _)| *p)
        .unwrap_or_else(|| panic!("no plant among {kids:?}"))
}

/// The number right after `prefix` in the line of `text` that starts with `prefix` and has
/// `marker` in it.
fn count_in(text: &str, prefix: &str, marker: &str) -> Option<u64> {
    text.lines()
        .filter(|l| l.contains(marker))
        .find_map(|l| l.strip_prefix(prefix)?.split(' ').next()?.parse().ok())
}

/// A test process publishes bogus commands and control messages into a running simulation as
/// fast as the plant takes them, each command claiming a pid of its own: the plant's memory
/// does not grow, its log of them is bounded, and the run's log is a clean run's.
#[test]
fn a_flood_of_bogus_messages_from_many_claimed_pids_leaves_the_plant_bounded() {
    let duration = 5.0;
    let mut bg = Run::spawn("strays-flood")
        .robots(3)
        .duration(duration)
        .realtime(1.0)
        .start();
    let plant = plant_of(&bg.wait_for_children());
    let bus = Bus::new(ServiceNames::new(bg.sim()), "flood").expect("a node on the bus");
    let commands = bus.commands(Access::Open).unwrap();
    let commands_event = bus.commands_event(Access::Open).unwrap();
    let control = bus.control(Access::Open).unwrap();
    let control_event = bus.control_event(Access::Open).unwrap();
    let frames = bus.measurements(Access::Open).unwrap();
    // Many publishers, so that each drain of the plant's queue brings many messages: the queue
    // holds 4 per publisher.
    let txs: Vec<_> = (0..32)
        .map(|_| commands.publisher_builder().create().unwrap())
        .collect();
    let wake = commands_event.notifier_builder().create().unwrap();
    let ctl = control.publisher_builder().create().unwrap();
    let ctl_wake = control_event.notifier_builder().create().unwrap();
    let rx = frames.subscriber_builder().create().unwrap();
    let mut tick = 0;
    let latest_tick = |tick: &mut u64| {
        while let Some(f) = rx.receive().unwrap() {
            *tick = f.user_header().tick;
        }
    };
    let bogus = |i: u64, tick: u64| {
        let pid = 1_000_000 + i as u32;
        let c = Command {
            tick,
            pid,
            schema: SCHEMA_VERSION,
            kind: CommandKind::Voltages.as_u32(),
            u_r_v: 1e3,
            u_l_v: -1e3,
            ..Command::default()
        };
        // Never a right-tick command for a robot of the run: that is the ownership test's.
        match i % 5 {
            0 => Command {
                robot: 3 + (i % 4000) as u32,
                ..c
            },
            1 => Command {
                robot: (i % 3) as u32,
                tick: tick + 100_000,
                ..c
            },
            2 => Command {
                robot: 3 + (i % 61) as u32,
                kind: CommandKind::Hello.as_u32(),
                ..c
            },
            3 => Command {
                robot: (i % 64) as u32,
                kind: 77,
                ..c
            },
            _ => Command {
                robot: 1,
                schema: SCHEMA_VERSION + 1,
                ..c
            },
        }
    };
    // Warm-up: one message of every publisher, so that the plant has mapped them all before
    // its memory is read.
    wait_until("the first frame", MARGIN, || {
        latest_tick(&mut tick);
        (tick > 0).then_some(())
    });
    for tx in &txs {
        formation_tests::send_command(tx, bogus(0, tick));
    }
    wake.notify().unwrap();
    let warm = tick + 200;
    wait_until("200 ticks after the warm-up", MARGIN, || {
        latest_tick(&mut tick);
        (tick >= warm).then_some(())
    });
    let before = memory_kib(plant);

    // The flood: about half the run.
    let (mut sent, mut controls) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(duration / 2.0) {
        latest_tick(&mut tick);
        for tx in &txs {
            for _ in 0..4 {
                sent += 1;
                formation_tests::send_command(tx, bogus(sent, tick));
            }
        }
        wake.notify().unwrap();
        let c = match controls % 2 {
            0 => PlantControl {
                kind: 99,
                ..PlantControl::default()
            },
            // A robot that is not in the run.
            _ => PlantControl {
                kind: ControlKind::RemoveRobot.as_u32(),
                robot: 50,
                ..PlantControl::default()
            },
        };
        ctl.send_copy(c).unwrap();
        ctl_wake.notify().unwrap();
        controls += 1;
        // Leave the plant a core now and then: the flood is to be heard, not to starve it.
        std::thread::sleep(Duration::from_micros(200));
    }
    let after = memory_kib(plant);
    drop((txs, wake, ctl, ctl_wake, rx));
    drop((
        commands,
        commands_event,
        control,
        control_event,
        frames,
        bus,
    ));

    eprintln!(
        "sent {sent} commands and {controls} control messages; plant VmRSS {} -> {} KiB, VmHWM {} -> {} KiB",
        before.0, after.0, before.1, after.1
    );
    let out = bg.wait(Duration::from_secs_f64(duration) + MARGIN);
    let err = &out.stderr;
    let logged = err.matches("plant: ignored a command from").count();
    let unlogged = count_in(err, "plant: ignored ", "not logged").unwrap_or(0);
    eprintln!("the plant logged {logged} bogus commands and counted the rest");
    assert!(
        logged <= LOGGED_SENDERS,
        "{logged} lines of ignored commands"
    );
    assert!(
        err.contains("other senders or reasons, not logged"),
        "the flood reached the plant: {err}"
    );
    assert!(unlogged > 0, "{err}");
    assert!(
        err.matches("plant: ignoring a control message").count() <= LOGGED_CONTROLS,
        "{err}"
    );
    // Bounded: what the plant holds did not grow with the flood (a margin for the allocator).
    assert!(
        after.1 <= before.1 + 1024,
        "the plant's peak memory grew from {} to {} KiB under the flood",
        before.1,
        after.1
    );
    assert!(
        out.file("trajectory.csv") == clean_log("strays-flood/clean", duration),
        "the flood changed the run's log"
    );
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}

/// A second `agent --robot ID` started by hand on a running simulation, for the leader and for
/// a follower, and a test process that answers every frame for every robot with the right
/// robot and tick but its own pid: the plant refuses the second agents' hellos and every
/// command not from a robot's owner, each second agent exits 3 naming the owner's pid, and the
/// run's log is a clean run's.
#[test]
fn a_second_agent_for_a_live_robot_is_refused_and_the_run_is_untouched() {
    let duration = 4.0;
    let mut bg = Run::spawn("strays-agent")
        .robots(3)
        .duration(duration)
        .realtime(1.0)
        .start();
    let kids = bg.wait_for_children();
    let owners = [agent_of(&kids, 0), agent_of(&kids, 1)];
    let sim = bg.sim().to_string();
    let scenario = bg.out().join("scenario.toml");
    let bus = Bus::new(ServiceNames::new(&sim), "impostor").expect("a node on the bus");
    let frames = bus.measurements(Access::Open).unwrap();
    let rx = frames.subscriber_builder().create().unwrap();
    wait_until("the first frame", MARGIN, || {
        rx.receive().unwrap().map(|_| ())
    });

    for (robot, owner) in [0, 1].into_iter().zip(owners) {
        let id = robot.to_string();
        let second = binary(
            "agent",
            &[
                "--sim",
                &sim,
                "--scenario",
                scenario.to_str().unwrap(),
                "--robot",
                &id,
                "--wait",
                "block",
            ],
        );
        assert_eq!(second.code(), Some(3), "robot {robot}: {}", second.stderr);
        let said = format!(
            "robot {robot}: error: simulation `{sim}` already has an agent for robot {robot}: pid {owner} answers for it"
        );
        assert!(second.stderr.contains(&said), "{}", second.stderr);
    }

    // Commands that differ from the agents' own by their pid only, sent as each frame comes,
    // before the agents have computed theirs.
    let commands = bus.commands(Access::Open).unwrap();
    let commands_event = bus.commands_event(Access::Open).unwrap();
    let tx = commands.publisher_builder().create().unwrap();
    let wake = commands_event.notifier_builder().create().unwrap();
    let me = std::process::id();
    let mut answered = 0;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(duration / 3.0) {
        let Some(f) = rx.receive().unwrap() else {
            std::thread::yield_now();
            continue;
        };
        for robot in 0..3 {
            let c = Command {
                tick: f.user_header().tick,
                robot,
                kind: CommandKind::Voltages.as_u32(),
                pid: me,
                schema: SCHEMA_VERSION,
                u_r_v: 1e3,
                u_l_v: -1e3,
                ..Command::default()
            };
            formation_tests::send_command(&tx, c);
        }
        wake.notify().unwrap();
        answered += 1;
    }
    eprintln!("answered {answered} frames for every robot with pid {me}");
    drop((tx, wake, rx, commands, commands_event, frames, bus));

    let out = bg.wait(Duration::from_secs_f64(duration) + MARGIN);
    let err = &out.stderr;
    for (robot, owner) in [0, 1].into_iter().zip(owners) {
        let refused = format!("a hello for robot {robot}, which pid {owner} answers for: refused");
        // Named once at most: a stray that reads a frame naming its robot's owner before its
        // first hello goes out sends nothing at all (which of the two comes first is timing).
        assert!(
            err.matches(&refused).count() <= 1,
            "named once at most: {err}"
        );
        let ignored = format!(
            "plant: ignored a command from robot {robot} (pid {me}): robot {robot} is answered for by pid {owner}"
        );
        assert!(err.contains(&ignored), "{err}");
    }
    assert!(
        out.file("trajectory.csv") == clean_log("strays-agent/clean", duration),
        "a second agent or another pid's commands changed the run's log"
    );
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}

/// A second `plant` started by hand on a running simulation, with the run's own configuration
/// and even its log file: it cannot publish a frame, so it exits 1 at once, naming the
/// simulation and the running plant's pid, without opening the log; the run finishes with a
/// clean run's log.
#[test]
fn a_second_plant_exits_at_once_and_the_run_is_untouched() {
    let duration = 3.0;
    let mut bg = Run::spawn("strays-plant")
        .robots(3)
        .duration(duration)
        .realtime(1.0)
        .start();
    let plant = plant_of(&bg.wait_for_children());
    let sim = bg.sim().to_string();
    let out = bg.out().to_path_buf();
    let bus = Bus::new(ServiceNames::new(&sim), "witness").expect("a node on the bus");
    let frames = bus.measurements(Access::Open).unwrap();
    let rx = frames.subscriber_builder().create().unwrap();
    wait_until("the first frame", MARGIN, || {
        rx.receive().unwrap().map(|_| ())
    });
    let path = |f: &str| out.join(f).to_str().unwrap().to_string();
    let second = binary(
        "plant",
        &[
            "--sim",
            &sim,
            "--config",
            &path("plant.toml"),
            "--log",
            &path("trajectory.csv"),
            "--wait",
            "block",
            "--startup-timeout",
            "1",
        ],
    );
    assert_eq!(second.code(), Some(1), "{}", second.stderr);
    let said = format!(
        "plant: error: simulation `{sim}` already has a plant (pid {plant}): a second plant cannot publish its measurements"
    );
    assert!(second.stderr.contains(&said), "{}", second.stderr);
    drop((rx, frames, bus));

    let done = bg.wait(Duration::from_secs_f64(duration) + MARGIN);
    assert!(
        !done.stderr.contains("ignored a frame of another publisher"),
        "no agent saw a frame of the second plant: {}",
        done.stderr
    );
    assert!(
        done.file("trajectory.csv") == clean_log("strays-plant/clean", duration),
        "a second plant changed the run's log"
    );
    assert_eq!(bus_leftovers(done.sim()), Vec::<String>::new());
}

/// Tool processes started by a test, killed if the test fails before they end.
struct Tools(Vec<std::process::Child>);

impl Drop for Tools {
    fn drop(&mut self) {
        for c in &mut self.0 {
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

/// More tools at once than the requests and replies services used to admit (8): with the
/// orchestrator stopped (SIGSTOP), `MAX_TOOLS` `remove` tools of unknown robots connect and
/// wait, two more find the services full and say so; once it goes on, each of the first gets its
/// refusal, and the run finishes.
#[test]
fn many_tools_at_once_each_get_their_answer_and_one_too_many_is_told_why() {
    use bus_types::services::MAX_TOOLS;
    let duration = 4.0;
    let mut bg = Run::spawn("strays-tools")
        .robots(3)
        .duration(duration)
        .realtime(1.0)
        .start();
    bg.wait_for_children();
    let sim = bg.sim().to_string();
    let bus = Bus::new(ServiceNames::new(&sim), "tools-witness").expect("a node on the bus");
    let requests = bus.requests(Access::Open).unwrap();
    bg.signal(libc::SIGSTOP);
    let n = MAX_TOOLS + 2;
    let mut tools = Tools(Vec::new());
    for i in 0..n {
        let robot = (100 + i).to_string();
        let mut cmd = formation_tests::binary_command("orchestrator");
        cmd.args(["remove", "--sim", &sim, "--robot", &robot])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        tools.0.push(cmd.spawn().expect("a tool starts"));
    }
    // Every tool is in (its request sent, waiting for the reply) or has given up.
    wait_until("every tool to connect or give up", MARGIN, || {
        let mut gone = 0;
        for c in &mut tools.0 {
            gone += usize::from(c.try_wait().unwrap().is_some());
        }
        let waiting = requests.dynamic_config().number_of_publishers();
        (waiting + gone >= n).then_some(())
    });
    bg.signal(libc::SIGCONT);
    let mut outputs = Vec::new();
    for c in std::mem::take(&mut tools.0) {
        outputs.push(c.wait_with_output().expect("a tool ends"));
    }
    let (mut refused, mut full) = (0, 0);
    for (i, o) in outputs.iter().enumerate() {
        let err = String::from_utf8_lossy(&o.stderr);
        eprintln!("tool {i}: {:?}: {err}", o.status);
        match o.status.code() {
            Some(2) if err.contains(&format!("robot {} is not in this simulation", 100 + i)) => {
                refused += 1
            }
            Some(1)
                if err.contains(&format!(
                    "error: simulation `{sim}` is serving as many tools as it can at once ({MAX_TOOLS}"
                )) =>
            {
                full += 1
            }
            _ => panic!("tool {i} ended with {:?}: {err}", o.status),
        }
    }
    assert_eq!((refused, full), (MAX_TOOLS, 2));
    drop((requests, bus));
    bg.wait(Duration::from_secs_f64(duration) + MARGIN);
}

/// A join the plant drops because its leader left in the meantime: the orchestrator stops the
/// joiner's agent and removes its share services while the run goes on, and the next join takes
/// its id again.
#[test]
fn a_dropped_join_has_its_agent_stopped_its_services_removed_and_its_id_reused() {
    // The joiner waits this long before it opens its ports; the test stops it (SIGSTOP) as
    // soon as it sees it, so that it cannot say hello before its leader is gone.
    let delay = Duration::from_millis(1000);
    let duration = 10.0;
    let mut bg = Run::spawn("strays-drop")
        .robots(3)
        .duration(duration)
        .realtime(1.0)
        .env("FORMATION_JOIN_DELAY_MS", &delay.as_millis().to_string())
        .start();
    bg.wait_for_children();
    let sim = bg.sim().to_string();
    let orchestrator_pid = bg.pid();
    let adder = {
        let sim = sim.clone();
        std::thread::spawn(move || orchestrator(&["add-follower", "--sim", &sim, "--leader", "2"]))
    };
    let joiner = wait_until(
        "the joiner (an agent started with --leader)",
        MARGIN,
        || {
            children_of(orchestrator_pid)
                .into_iter()
                .map(|(p, _)| p)
                .find(|p| {
                    std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                        .is_ok_and(|c| c.contains("--leader"))
                })
        },
    );
    unsafe {
        libc::kill(joiner as i32, libc::SIGSTOP);
    }
    // Its leader leaves; robot 2 leads the pending joiner, so --reassign (to robot 0).
    let removed = orchestrator(&["remove", "--sim", &sim, "--robot", "2", "--reassign"]);
    assert!(removed.success(), "{}", removed.stderr);
    let add = adder.join().unwrap();
    assert_eq!(add.code(), Some(1), "{}", add.stderr);
    assert!(
        add.stderr
            .contains("robot 3 did not join: the plant dropped it"),
        "{}",
        add.stderr
    );
    // The orchestrator stops it (SIGTERM, SIGCONT): it ends its delay and exits by itself.
    let grace = Duration::from_secs(3);
    wait_until("the dropped joiner to exit", delay + grace + MARGIN, || {
        (!process_alive(joiner)).then_some(())
    });
    let share = "/robot/3/share";
    wait_until("robot 3's share services to be removed", MARGIN, || {
        let left = bus_leftovers(&sim);
        (!left.iter().any(|s| s.contains(share))).then_some(())
    });
    assert!(process_alive(orchestrator_pid), "the run goes on");

    // Its id is free again: the next join is robot 3, with new share services.
    let again = orchestrator(&["add-follower", "--sim", &sim, "--leader", "0"]);
    assert!(again.success(), "{}", again.stderr);
    assert!(again.stdout.contains("robot 3 (pid"), "{}", again.stdout);

    let out = bg.wait(Duration::from_secs_f64(duration) + MARGIN);
    let err = &out.stderr;
    assert!(
        err.contains(&format!(
            "the plant dropped robot 3's join; stopping its agent (pid {joiner})"
        )),
        "{err}"
    );
    assert!(
        !err.contains("did not exit within"),
        "it exited by itself: {err}"
    );
    let rows = out.rows();
    let first = rows.iter().find(|r| r.robot == 3).expect("robot 3 joined");
    assert!(
        again
            .stdout
            .contains(&format!("joined at tick {}", first.tick)),
        "{}",
        again.stdout
    );
    let clean = clean_log("strays-drop/clean", duration);
    assert!(
        lines_of(&out.file("trajectory.csv"), &[0, 1]) == lines_of(&clean, &[0, 1]),
        "robots 0 and 1 are untouched"
    );
    assert_eq!(bus_leftovers(out.sim()), Vec::<String>::new());
}
