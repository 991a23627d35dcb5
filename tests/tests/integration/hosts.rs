//! Robots on other hosts (issue 13): some robots' agents run under a `formation-host serve`
//! daemon, the "other host", paired with this orchestrator (`formation-host pair`, one pairing
//! for the whole binary) and reached over mutual TLS on loopback; the plant and the orchestrator
//! stay here. Both "hosts" are this machine: the daemon's part of a simulation `S` lives on the
//! bus as `S.B`, so the two never share a service.
//!
//! Lockstep makes the logs independent of the latency: every run here writes the bytes of the
//! same run with every agent local. A remote agent, the bridge or the daemon killed mid-run ends
//! the run within the tick timeout naming the robot and the host, with whole logs and nothing
//! left on either side.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use formation_tests::{
    agent_of, assert_same_output, assert_whole_ticks, binary_command, bus_leftovers, children_of,
    deadline_after, exclusive, orchestrator, process_alive, scratch_dir, wait_until, Background,
    Run, DEFAULT_STALL, LOAD_MARGIN,
};

/// The name of the other host in every test.
const HOST: &str = "B";

/// The pairings directory of every test here: one pairing with host B, made on first use.
fn pairings() -> &'static PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch_dir("hosts-pairings");
        let out = binary_command("formation-host")
            .args(["pair", "--host", HOST, "--pairings"])
            .arg(&dir)
            .output()
            .expect("formation-host pair runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

/// A free loopback TCP port (the kernel's pick, released for the daemon to take).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
    l.local_addr().unwrap().port()
}

/// A `formation-host serve` daemon on a loopback port of its own; killed (and its agents with
/// it) when dropped.
struct Daemon {
    child: Child,
    endpoint: String,
    stderr: PathBuf,
}

impl Daemon {
    fn start(test: &str, extra: &[&str]) -> Self {
        // Beside the test's runs, not in them: a run clears its own directory.
        let dir = scratch_dir(&format!("{test}-daemon"));
        let endpoint = format!("tls/127.0.0.1:{}", free_port());
        let stderr = dir.join("daemon.stderr");
        let mut cmd: Command = binary_command("formation-host");
        cmd.args(["serve", "--name", HOST, "--listen", &endpoint])
            .env("FORMATION_PAIRINGS", pairings())
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&stderr).unwrap());
        {
            use std::os::unix::process::CommandExt as _;
            cmd.process_group(0);
        }
        eprintln!("$ {cmd:?} &");
        let child = cmd.spawn().expect("formation-host starts");
        let d = Self {
            child,
            endpoint,
            stderr,
        };
        wait_until("the daemon to listen", Duration::from_secs(20), || {
            d.log().contains("is serving").then_some(())
        });
        d
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// `--zenoh-connect` to this daemon.
    fn connect(&self) -> [&str; 2] {
        ["--zenoh-connect", &self.endpoint]
    }

    /// The agents it runs now.
    fn agents(&self) -> Vec<(u32, String)> {
        children_of(self.pid())
    }

    /// Stops it (SIGTERM) and waits for it; returns its stderr.
    fn stop(mut self) -> String {
        unsafe {
            libc::kill(self.pid() as i32, libc::SIGTERM);
        }
        let what = format!("the daemon (pid {}) to exit", self.pid());
        wait_until(&what, deadline_after(Duration::from_secs(6)), || {
            self.child.try_wait().unwrap()
        });
        let log = self.log();
        eprintln!("--- daemon stderr\n{log}---");
        log
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let kids = self.agents();
            let _ = self.child.kill();
            let _ = self.child.wait();
            for (pid, _) in kids {
                unsafe {
                    libc::kill(pid as i32, libc::SIGKILL);
                }
            }
            eprintln!(
                "killed the daemon left running; its stderr:\n{}",
                self.log()
            );
        }
    }
}

/// `spawn` with each of `remote` on the other host.
fn remote_run(name: &str, daemon: &Daemon, remote: &[u32]) -> Run {
    let mut run = Run::spawn(name);
    for id in remote {
        run = run.arg("--remote", format!("{id}@{HOST}"));
    }
    let [flag, endpoint] = daemon.connect();
    run.arg(flag, endpoint)
        .env("FORMATION_PAIRINGS", &pairings().display().to_string())
}

/// Without a pairing with the host, `spawn --remote` fails before tick 0 saying how to pair.
#[test]
fn spawn_remote_without_a_pairing_says_how_to_pair() {
    let name = "hosts-unpaired";
    let empty = scratch_dir(&format!("{name}-pairings"));
    let out = Run::spawn(name)
        .arg("--remote", format!("2@{HOST}"))
        .env("FORMATION_PAIRINGS", &empty.display().to_string())
        .unchecked()
        .run();
    assert_eq!(out.code(), Some(1), "{}", out.stderr);
    for want in [
        "robots 2 cannot run on host B: no pairing with host B",
        "formation-host pair --host B",
    ] {
        assert!(out.stderr.contains(want), "{want}: {}", out.stderr);
    }
    assert_nothing_left(out.sim());
}

/// A daemon takes at most `--max-sims` simulations at once and `--max-robots` robots each; a
/// run past either is refused before tick 0, naming the limit.
#[test]
fn a_daemon_refuses_runs_past_its_limits_naming_them() {
    let name = "hosts-limits";
    let daemon = Daemon::start(name, &["--max-sims", "1", "--max-robots", "1"]);
    let two = remote_run(&format!("{name}/two"), &daemon, &[1, 2])
        .unchecked()
        .run();
    assert_eq!(two.code(), Some(1), "{}", two.stderr);
    assert!(
        two.stderr
            .contains("asks host B to run 2 robots, more than its limit of 1 (serve --max-robots)"),
        "{}",
        two.stderr
    );
    // One run holds the host's one simulation; a second is refused meanwhile.
    let mut first = remote_run(&format!("{name}/first"), &daemon, &[2])
        .duration(600.0)
        .unchecked()
        .start();
    first.wait_for_tick(10, Duration::from_secs(30));
    let second = remote_run(&format!("{name}/second"), &daemon, &[2])
        .unchecked()
        .run();
    assert_eq!(second.code(), Some(1), "{}", second.stderr);
    assert!(
        second.stderr.contains(
            "host B runs 1 simulation already, the most it takes at once (serve --max-sims)"
        ),
        "{}",
        second.stderr
    );
    unsafe {
        libc::kill(first.pid() as i32, libc::SIGINT);
    }
    let out = first.wait(Duration::from_secs(30));
    assert_eq!(out.code(), Some(130), "{}", out.stderr);
    assert_nothing_left(out.sim());
    daemon.stop();
}

/// A robot whose agent is only a command line cannot run on another host: refused by name before
/// anything starts, saying to name a declared program.
#[test]
fn a_command_line_agent_is_not_sent_to_another_host() {
    let name = "hosts-command";
    let dir = scratch_dir(name);
    let scenario = dir.join("s.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/wedge-s-curve-python.toml"
    ))
    .unwrap()
    .replace(r#", program = "paper-py""#, "");
    std::fs::write(&scenario, text).unwrap();
    let out = Run::spawn(&format!("{name}/run"))
        .scenario(&scenario)
        .arg("--remote", format!("2@{HOST}"))
        .unchecked()
        .run();
    assert_eq!(out.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr
            .contains("robot 2's agent is a command line, and no host runs a command line sent over the network"),
        "{}",
        out.stderr
    );
}

/// What no run may leave: nothing of `sim` on the bus, here or on the other host.
fn assert_nothing_left(sim: &str) {
    let on_host = format!("{sim}.{HOST}");
    // The other host's part goes once its daemon has reaped the agents: give it its grace.
    let what = format!("the services of {sim} and {on_host} to go");
    wait_until(&what, deadline_after(Duration::from_secs(3)), || {
        (bus_leftovers(sim).is_empty() && bus_leftovers(&on_host).is_empty()).then_some(())
    });
}

/// The s-curve wedge with `remote` on the other host writes the local run's bytes.
fn same_as_local(name: &str, flags: &[(&str, &str)], remote: &[u32]) {
    let daemon = Daemon::start(name, &[]);
    let mut local = Run::spawn(&format!("{name}/local"));
    let mut far = remote_run(&format!("{name}/remote"), &daemon, remote);
    for (f, v) in flags {
        local = local.arg(f, v);
        far = far.arg(f, v);
    }
    let local = local.run();
    let far = far.run();
    assert_same_output(&local, &far);
    assert!(
        far.stderr.contains(&format!("run on host {HOST}")),
        "{}",
        far.stderr
    );
    assert_nothing_left(far.sim());
    let log = daemon.stop();
    assert!(
        log.contains(&format!("simulation `{}` ended", far.sim())),
        "{log}"
    );
}

#[test]
fn robot_2_on_another_host_writes_the_local_logs_byte_for_byte() {
    same_as_local("hosts-one", &[], &[2]);
}

#[test]
fn all_three_agents_on_another_host_write_the_local_logs_byte_for_byte() {
    same_as_local("hosts-all", &[], &[0, 1, 2]);
}

#[test]
fn a_9_robot_wedge_split_over_two_hosts_writes_the_local_logs_byte_for_byte() {
    // The leader and every other follower over there: shares cross both ways.
    same_as_local(
        "hosts-nine",
        &[("--formation", "wedge"), ("--robots", "9")],
        &[0, 2, 4, 6, 8],
    );
}

/// A host of another bus schema refuses the simulation by name, before anything starts here.
#[test]
fn a_host_of_another_schema_is_refused_naming_both_versions() {
    let name = "hosts-schema";
    let other = bus_types::SCHEMA_VERSION + 1;
    let daemon = Daemon::start(name, &["--claim-schema", &other.to_string()]);
    let out = remote_run(name, &daemon, &[2]).unchecked().run();
    assert_eq!(out.code(), Some(1), "{}", out.stderr);
    let want =
        format!("robots 2 cannot run on host {HOST}: host {HOST} speaks bus schema v{other}");
    assert!(out.stderr.contains(&want), "{}", out.stderr);
    assert!(
        out.stderr
            .contains(&format!("speaks v{}", bus_types::SCHEMA_VERSION)),
        "{}",
        out.stderr
    );
    assert!(daemon.agents().is_empty(), "the host started agents");
    assert_nothing_left(out.sim());
    daemon.stop();
}

/// Which participant a fault test kills.
#[derive(Debug, Clone, Copy)]
enum Victim {
    RemoteAgent,
    Bridge,
    Daemon,
    Plant,
    /// kill -9 of the orchestrator: no message, its children end by themselves.
    Orchestrator,
    /// SIGINT to the orchestrator, as Ctrl-C: exit 130.
    CtrlC,
    /// SIGSTOP of the daemon: the link stalls; the plant's tick timeout names robot and host.
    Stall,
}

/// Starts a long run with robot 2 on the other host and waits until it logs; returns it.
fn long_remote_run(name: &str, daemon: &Daemon, tick_timeout: f64) -> Background {
    let mut bg = remote_run(name, daemon, &[2])
        .duration(600.0)
        .tick_timeout(tick_timeout)
        .unchecked()
        .start();
    // Within the run's startup timeout (the other host's agent too), then a tick's.
    bg.wait_for_tick(3, DEFAULT_STALL);
    bg
}

fn kill_mid_run(victim: Victim) {
    let _alone = exclusive();
    let name = format!("hosts-kill-{victim:?}").to_lowercase();
    let daemon = Daemon::start(&name, &[]);
    let tick_timeout = 1.0;
    let mut bg = long_remote_run(&name, &daemon, tick_timeout);
    // Every participant the test may kill: the bridge and the plant here, robot 2's agent there
    // (all running once ticks are logged; looked for until they are seen, to be sure).
    let robot_2 = "--robot\u{0}2\u{0}";
    let (here, there) = wait_until(
        "the bridge and the plant here, robot 2's agent on the other host",
        deadline_after(Duration::from_secs_f64(tick_timeout)),
        || {
            let (here, there) = (children_of(bg.pid()), daemon.agents());
            let up = ["formation-host", "plant"]
                .iter()
                .all(|name| here.iter().any(|(_, c)| c == name))
                && there.iter().any(|(p, _)| {
                    std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                        .is_ok_and(|c| c.contains(robot_2))
                });
            up.then_some((here, there))
        },
    );
    let bridge = here
        .iter()
        .find(|(_, c)| c == "formation-host")
        .expect("a bridge")
        .0;
    let remote = agent_of(&there, 2);
    let plant = here.iter().find(|(_, c)| c == "plant").expect("a plant").0;
    let (pid, named) = match victim {
        Victim::RemoteAgent => (
            remote,
            format!("robot 2 (pid {remote} on host {HOST}) was killed by signal 9 (SIGKILL)"),
        ),
        Victim::Bridge => (
            bridge,
            format!(
                "the bridge to host {HOST} (pid {bridge}) was killed by signal 9 (SIGKILL): robot 2 on host {HOST} cut off"
            ),
        ),
        // Its end is noticed by the closed connection, or (over QUIC, or a host that crashed)
        // by zenoh's lease or the plant's tick timeout, whichever comes first; each names the
        // host (checked below).
        Victim::Daemon => (daemon.pid(), String::new()),
        Victim::Plant => (
            plant,
            format!("the plant (pid {plant}) was killed by signal 9 (SIGKILL)"),
        ),
        Victim::Orchestrator => (bg.pid(), String::new()),
        Victim::CtrlC => (bg.pid(), "interrupted after tick".to_string()),
        Victim::Stall => (
            daemon.pid(),
            format!("robot 2 (pid {remote} on host {HOST}) sent no command for tick"),
        ),
    };
    let signal = match victim {
        Victim::CtrlC => libc::SIGINT,
        Victim::Stall => libc::SIGSTOP,
        _ => libc::SIGKILL,
    };
    eprintln!("signal {signal} to {victim:?} (pid {pid})");
    let killed = Instant::now();
    unsafe {
        libc::kill(pid as i32, signal);
    }
    let out = bg.wait(Duration::from_secs(60));
    let took = killed.elapsed();
    eprintln!("the orchestrator ended {took:?} after the kill");
    if let Victim::Stall = victim {
        // The link is back: the daemon finds its bridge gone and stops its part of the run.
        unsafe {
            libc::kill(daemon.pid() as i32, libc::SIGCONT);
        }
    }
    // A silent peer (no closed connection) is noticed within zenoh's lease (2 s).
    let deadline = Duration::from_secs_f64(tick_timeout)
        + Duration::from_secs(1)
        + LOAD_MARGIN
        + match victim {
            Victim::Daemon | Victim::Bridge => Duration::from_secs(2),
            _ => Duration::ZERO,
        };
    assert!(took < deadline, "took {took:?} (deadline {deadline:?})");
    let code = match victim {
        Victim::Orchestrator => None,
        Victim::CtrlC => Some(130),
        _ => Some(1),
    };
    assert_eq!(out.code(), code, "{}", out.stderr);
    assert!(out.stderr.contains(&named), "{}", out.stderr);
    if matches!(victim, Victim::Daemon) {
        let gone = format!("host {HOST} is gone");
        let silent = format!("on host {HOST}) sent no command for tick");
        assert!(
            out.stderr.contains(&gone) || out.stderr.contains(&silent),
            "{}",
            out.stderr
        );
    }
    if code == Some(1) {
        assert!(out.stderr.contains("log kept in"), "{}", out.stderr);
    }
    // Nothing left running on either side. The daemon notices a killed bridge (at once, or
    // within zenoh's lease of 2 s), then stops its agents. A killed orchestrator does not wait
    // for its plant, which flushes its log on its way out (SIGTERM at its parent's death): the
    // logs are read once their writer has ended (read before, under CI's load, one ended inside
    // a line the plant's buffer had just written out).
    let what = "every process of the run, here and there, to end";
    wait_until(what, deadline_after(Duration::from_secs(5)), || {
        here.iter()
            .chain(&there)
            .all(|(p, _)| !process_alive(*p))
            .then_some(())
    });
    assert_whole_ticks(&out.path("trajectory.csv"), &[0, 1, 2]);
    assert_whole_ticks(&out.path("adaptation.csv"), &[0, 1, 2]);
    // Nothing left on either bus.
    match victim {
        // What a killed orchestrator made here is swept by the next run of its name (see
        // faults.rs); the other host's part its daemon removes.
        Victim::Orchestrator => {
            let on_host = format!("{}.{HOST}", out.sim());
            wait_until(
                "the other host's services to go",
                deadline_after(Duration::from_secs(3)),
                || bus_leftovers(&on_host).is_empty().then_some(()),
            );
        }
        _ => assert_nothing_left(out.sim()),
    }
    match victim {
        Victim::Daemon => drop(daemon),
        _ => {
            let log = daemon.stop();
            assert!(log.contains("ended on host"), "{log}");
        }
    }
}

#[test]
fn kill_9_of_the_remote_agent_names_robot_and_host() {
    kill_mid_run(Victim::RemoteAgent);
}

#[test]
fn kill_9_of_the_bridge_names_robot_and_host() {
    kill_mid_run(Victim::Bridge);
}

#[test]
fn kill_9_of_the_daemon_names_robot_and_host() {
    kill_mid_run(Victim::Daemon);
}

#[test]
fn kill_9_of_the_plant_stops_the_remote_agent_too() {
    kill_mid_run(Victim::Plant);
}

#[test]
fn kill_9_of_the_orchestrator_stops_both_hosts() {
    kill_mid_run(Victim::Orchestrator);
}

#[test]
fn a_stalled_host_is_named_after_the_tick_timeout() {
    kill_mid_run(Victim::Stall);
}

#[test]
fn ctrl_c_stops_both_hosts_with_whole_logs() {
    kill_mid_run(Victim::CtrlC);
}

/// A follower added at run time on the other host joins and converges like a local one, and
/// `remove --reassign` takes it out again, handing its follower here to a robot over there.
#[test]
fn a_remote_follower_added_at_run_time_converges_and_leaves_with_remove() {
    // Alone: under the whole suite's load a paced 12 s run once ended before the remote join
    // was through; the run is longer for the same reason.
    let _alone = exclusive();
    let name = "hosts-join";
    // The joiner over there runs a program the host declares (here the agent binary itself).
    let declared = format!(
        "declared-agent={}",
        formation_tests::bin_path("agent").display()
    );
    let daemon = Daemon::start(name, &["--agent", &declared]);
    let (pace, duration) = (2.0, 20.0);
    let mut bg = remote_run(name, &daemon, &[2])
        .duration(duration)
        .realtime(pace)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    bg.wait_for_tick(100, Duration::from_secs(30));
    // A program the host does not declare is refused, naming what it offers.
    let refused = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "2",
        "--host",
        HOST,
        "--program",
        "sh",
    ]);
    assert!(!refused.success(), "{}", refused.stdout);
    assert!(
        refused
            .stderr
            .contains("host B does not offer a program `sh`; it offers: builtin, declared-agent"),
        "{}",
        refused.stderr
    );
    // It follows robot 2, which runs over there too: the share never leaves the other host.
    let add = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "2",
        "--bearing",
        "-120",
        "--host",
        HOST,
        "--program",
        "declared-agent",
    ]);
    assert!(add.success(), "{}", add.stderr);
    assert!(
        add.stdout.contains("robot 3 (pid")
            && add
                .stdout
                .contains(&format!("on host {HOST}) joined at tick")),
        "{}",
        add.stdout
    );
    // And one here that follows the remote joiner: its share comes up from the other host.
    let add_here = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "3",
        "--bearing",
        "180",
    ]);
    assert!(add_here.success(), "{}", add_here.stderr);
    // Once both have settled (3 s simulated after the second join: a simulated time, since a
    // loaded machine runs this far slower than the pace), the remote joiner leaves and its
    // follower here is handed to robot 2, over there: `remove` works across hosts too.
    let joined: u64 = add_here
        .stdout
        .split("joined at tick ")
        .nth(1)
        .and_then(|t| t.split(',').next()?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no join tick in {}", add_here.stdout));
    bg.wait_for_tick(joined + 3000, Duration::from_secs(30));
    let remove = orchestrator(&["remove", "--sim", &sim, "--robot", "3", "--reassign"]);
    assert!(remove.success(), "{}", remove.stderr);
    // 20 000 ticks with hops over zenoh each: 10 s paced, but far slower on a loaded machine
    // (seen: 10 s simulated in a minute, with two busy loops beside the suite), so the run
    // fails only when it stops moving.
    let out = bg.wait_while_progressing(Duration::from_secs(30));
    let last = |id: u32| {
        out.rows()
            .iter()
            .filter(|r| r.robot == id)
            .map(|r| r.tick)
            .max()
    };
    let end = (duration / 0.001) as u64;
    assert!(
        last(3).is_some_and(|t| t < end),
        "robot 3 left: {:?}",
        last(3)
    );
    assert_eq!(last(4), Some(end), "robot 4 runs to the end");
    assert!(
        out.stderr.contains("robot 4 follows robot 2 from tick"),
        "{}",
        out.stderr
    );
    let rows = out.rows();
    let joiner = |id: u32| -> Vec<_> { rows.iter().filter(|r| r.robot == id).collect() };
    // The remote joiner reaches its slot behind robot 2 within 3 s.
    let three = joiner(3);
    let settled = three
        .iter()
        .find(|r| r.formation.unwrap().separation.abs() < 0.01)
        .expect("robot 3 never settles");
    assert!(
        settled.t - three[0].t < 3.0,
        "robot 3 took {} s",
        settled.t - three[0].t
    );
    // Robot 4 joins behind robot 3 while robot 3 is still in its own transient, and its path
    // there depends on the two join ticks (a CI run's 302 and 329: not within 0.01 m before
    // robot 3 left, 3 s later; the same test here at 286 and 325: within 0.5 s). Reassigned to
    // robot 2, it holds its slot by the end: the last second within 1 cm.
    let four = joiner(4);
    let last_second: Vec<_> = four.iter().filter(|r| r.t > duration - 1.0).collect();
    assert!(
        !last_second.is_empty(),
        "robot 4 has no rows in the last second"
    );
    for r in last_second {
        let e = r.formation.unwrap().separation;
        assert!(
            e.abs() < 0.01,
            "robot 4 at t = {}: separation error {e}",
            r.t
        );
    }
    // The others are untouched by the arrivals: the same lines as a run without them.
    let alone = Run::simulate(&format!("{name}/alone"))
        .duration(duration)
        .run();
    let lines = |csv: &str| -> Vec<String> {
        csv.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(2).unwrap().parse::<u32>().unwrap() < 3)
            .map(str::to_string)
            .collect()
    };
    assert!(lines(&out.file("trajectory.csv")) == lines(&alone.file("trajectory.csv")));
    assert_nothing_left(&sim);
    daemon.stop();
}
