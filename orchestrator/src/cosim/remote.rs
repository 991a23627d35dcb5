//! Robots whose agents run on other hosts, as the orchestrator sees them (docs/hosts.md).
//!
//! The orchestrator does not speak zenoh: for each other host it starts one `formation-host
//! bridge` (crate `formation-hosts`, built only for runs that have remote robots) and talks to it
//! in JSON lines, requests on its stdin and reports on its stdout. A remote agent is a
//! [`ChildProcess`] like a local one ([`RemoteAgent`]): its signals go to the bridge, which has
//! the host's daemon deliver them, and its exit comes back the same way. The bridge's own end is
//! watched like a child's: a bridge that exits non-zero mid-run ends the run with a message
//! naming the host and its robots ([`Hosts::check`]).

use std::collections::{HashMap, VecDeque};
use std::io::{BufRead as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{ChildStdin, Command, ExitStatus};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::codes::BridgeExit;
use bus_types::host_to_orchestrator::Report;
use bus_types::orchestrator_to_host::{Control, Join};
use bus_types::WaitMode;

use crate::cosim::children::{describe, ChildProcess, RemoteProcess, Role};
use crate::run_config::RemoteSpec;
use bus_types::JoinSlot;

/// What a bridge has reported, filled by the thread that reads its stdout.
#[derive(Default)]
struct BridgeState {
    /// The host's simulation name, once it is ready.
    ready: Option<String>,
    /// Agents started (robot, pid) or not (robot, reason), in order.
    started: VecDeque<(u32, Result<u32, String>)>,
    /// Raw wait statuses of exited agents, by pid.
    exited: HashMap<u32, i32>,
    /// The bridge's last word on why it stops (a refusal, a host gone).
    reason: Option<String>,
    /// The bridge's stdout is closed: nothing more will come.
    closed: bool,
}

/// The orchestrator's end of one bridge.
pub struct BridgePipe {
    host: String,
    stdin: Mutex<Option<ChildStdin>>,
    state: Mutex<BridgeState>,
    changed: Condvar,
}

impl BridgePipe {
    /// Sends one request; a bridge that is gone takes none.
    fn send(&self, c: &Control) {
        let line = serde_json::to_string(c).expect("a control message serializes");
        if let Some(w) = self.stdin.lock().expect("not poisoned").as_mut() {
            let _ = writeln!(w, "{line}").and_then(|()| w.flush());
        }
    }

    /// Waits until `f` gives an answer, the bridge's stdout closes or `limit` passes.
    fn wait_for<T>(
        &self,
        limit: Duration,
        mut f: impl FnMut(&mut BridgeState) -> Option<T>,
    ) -> Option<T> {
        let start = Instant::now();
        let mut s = self.state.lock().expect("not poisoned");
        loop {
            if let Some(t) = f(&mut s) {
                return Some(t);
            }
            let left = limit.checked_sub(start.elapsed())?;
            if s.closed {
                return None;
            }
            s = self
                .changed
                .wait_timeout(s, left.min(Duration::from_millis(50)))
                .expect("not poisoned")
                .0;
        }
    }

    fn read(self: Arc<Self>, stdout: std::process::ChildStdout) {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let Ok(report) = serde_json::from_str::<Report>(&line) else {
                eprintln!(
                    "orchestrator: the bridge to host {} said: {line}",
                    self.host
                );
                continue;
            };
            let mut s = self.state.lock().expect("not poisoned");
            match report {
                Report::Ready { local_sim } => s.ready = Some(local_sim),
                Report::Started { robot, pid } => s.started.push_back((robot, Ok(pid))),
                Report::Failed { robot, reason } => s.started.push_back((robot, Err(reason))),
                Report::Exited { pid, status, .. } => {
                    s.exited.insert(pid, status);
                }
                Report::Refused { reason } => s.reason = Some(reason),
                Report::Done => {}
            }
            drop(s);
            self.changed.notify_all();
        }
        self.state.lock().expect("not poisoned").closed = true;
        self.changed.notify_all();
    }
}

/// A robot's agent on another host: its signals and its exit go through the host's bridge.
pub struct RemoteAgent {
    robot: u32,
    pid: u32,
    link: Arc<BridgePipe>,
}

/// What a remote agent is taken to have ended with when its bridge went away before saying.
fn lost() -> ExitStatus {
    use std::os::unix::process::ExitStatusExt as _;
    ExitStatus::from_raw(libc::SIGKILL)
}

impl RemoteProcess for RemoteAgent {
    /// Its pid on its host.
    fn pid(&self) -> u32 {
        self.pid
    }

    /// Its host.
    fn host(&self) -> &str {
        &self.link.host
    }

    /// Its exit status, once its daemon has reported it (or its bridge is gone).
    fn exit_status(&self) -> Option<ExitStatus> {
        use std::os::unix::process::ExitStatusExt as _;
        let s = self.link.state.lock().expect("not poisoned");
        match s.exited.get(&self.pid) {
            Some(&raw) => Some(ExitStatus::from_raw(raw)),
            None if s.closed => Some(lost()),
            None => None,
        }
    }

    /// Has the host's daemon send `signal` to it.
    fn signal(&self, signal: libc::c_int) {
        self.link.send(&Control::Signal {
            robot: self.robot,
            pid: self.pid,
            signal,
        });
    }

    /// Waits (a few seconds at most) for the exit of an agent sent SIGKILL.
    fn wait_killed(&self) -> ExitStatus {
        let pid = self.pid;
        self.link
            .wait_for(Duration::from_secs(2), |s| {
                s.exited.get(&pid).map(|&raw| {
                    use std::os::unix::process::ExitStatusExt as _;
                    ExitStatus::from_raw(raw)
                })
            })
            .unwrap_or_else(lost)
    }
}

/// How long a bridge told the run is over waits for its host to confirm before it is told
/// again: a live daemon confirms within milliseconds of its agents' exit.
const HOST_CONFIRMS: Duration = Duration::from_millis(300);

/// One bridge.
struct Bridge {
    host: String,
    /// The robots it relays (scenario robots and joiners).
    robots: Vec<u32>,
    child: ChildProcess,
    link: Arc<BridgePipe>,
}

/// A bridge that ended mid-run.
pub struct BridgeDown {
    /// Its host.
    pub host: String,
    /// Its pid.
    pub pid: u32,
    /// How it ended.
    pub status: ExitStatus,
    /// The robots it relayed.
    pub robots: Vec<u32>,
    /// Its own account, if it gave one.
    pub reason: Option<String>,
}

impl BridgeDown {
    /// "host B is gone ... robots 2, 5 ran there" or "the bridge to host B (pid N) was killed
    /// ...", for the run's end message.
    pub fn describe(&self) -> String {
        let robots: Vec<String> = self.robots.iter().map(u32::to_string).collect();
        let robots = match robots.len() {
            1 => format!("robot {} on host {}", robots[0], self.host),
            _ => format!("robots {} on host {}", robots.join(", "), self.host),
        };
        match self.status.code().map(BridgeExit::try_from) {
            Some(Ok(BridgeExit::HostLost)) => format!(
                "host {} is gone (its formation-host daemon left zenoh: it died, or the connection to it was lost): {robots} cut off",
                self.host
            ),
            _ => format!(
                "the bridge to host {} (pid {}) {}{}: {robots} cut off",
                self.host,
                self.pid,
                describe(self.status),
                self.reason.as_ref().map_or(String::new(), |r| format!(" ({r})"))
            ),
        }
    }
}

/// Every bridge of a run.
#[derive(Default)]
pub struct Hosts {
    bridges: Vec<Bridge>,
}

/// The `formation-host` binary beside the others.
pub fn bridge_binary(bin_dir: &Path) -> PathBuf {
    bin_dir.join("formation-host")
}

/// How `Hosts::start` wants to start the bridges.
pub struct BridgePlan<'a> {
    /// Where `formation-host` is.
    pub bin_dir: &'a Path,
    /// The simulation name.
    pub sim: &'a str,
    /// The resolved scenario file.
    pub scenario: &'a Path,
    /// The local processes' wait mode.
    pub wait: WaitMode,
    /// How long a host may take to start its agents.
    pub startup_timeout: Duration,
    /// Print nothing but errors.
    pub quiet: bool,
    /// Robot ids the run's bus holds (its frame's entries).
    pub max_robots: u32,
}

impl Hosts {
    /// Starts one bridge per host of `spec` and waits until each host runs its robots' agents,
    /// which are pushed onto `agents`. Fails naming the host that did not.
    pub fn start(
        spec: &RemoteSpec,
        plan: &BridgePlan<'_>,
        agents: &mut Vec<ChildProcess>,
    ) -> anyhow::Result<Self> {
        let mut me = Hosts::default();
        for (host, robots) in &spec.hosts {
            let mut cmd = Command::new(bridge_binary(plan.bin_dir));
            let ids: Vec<String> = robots.iter().map(u32::to_string).collect();
            cmd.arg("bridge")
                .arg("--sim")
                .arg(plan.sim)
                .arg("--host")
                .arg(host)
                .arg("--robots")
                .arg(ids.join(","))
                .arg("--scenario")
                .arg(plan.scenario)
                .arg("--wait")
                .arg(plan.wait.to_string())
                .arg("--startup-timeout")
                .arg(plan.startup_timeout.as_secs_f64().to_string())
                .arg("--max-robots")
                .arg(plan.max_robots.to_string());
            if let Some(f) = &spec.zenoh_config {
                cmd.arg("--zenoh-config").arg(f);
            } else if let Some(e) = &spec.zenoh_connect {
                cmd.arg("--connect").arg(e);
            }
            if let Some(d) = &spec.pairings {
                cmd.arg("--pairings").arg(d);
            }
            let (child, stdin, stdout) = ChildProcess::spawn_piped(Role::Bridge, cmd)
                .with_context(|| format!("cannot start the bridge to host {host}"))?;
            let link = Arc::new(BridgePipe {
                host: host.clone(),
                stdin: Mutex::new(Some(stdin)),
                state: Mutex::new(BridgeState::default()),
                changed: Condvar::new(),
            });
            let reader = link.clone();
            std::thread::spawn(move || reader.read(stdout));
            me.bridges.push(Bridge {
                host: host.clone(),
                robots: robots.clone(),
                child,
                link,
            });
        }
        // Every host at once: their daemons start their agents in parallel.
        let limit = plan.startup_timeout + Duration::from_secs(2);
        for b in &mut me.bridges {
            let ready = b.link.wait_for(limit, |s| s.ready.clone());
            let mut s = b.link.state.lock().expect("not poisoned");
            while let Some((robot, pid)) = s.started.pop_front() {
                match pid {
                    Ok(pid) => agents.push(ChildProcess::remote(
                        robot,
                        RemoteAgent {
                            robot,
                            pid,
                            link: b.link.clone(),
                        },
                    )),
                    Err(why) => eprintln!(
                        "orchestrator: robot {robot} did not start on host {}: {why}",
                        b.host
                    ),
                }
            }
            if ready.is_none() {
                let reason = s.reason.clone();
                drop(s);
                let st = b.child.wait_for(Duration::from_secs(1));
                let ids: Vec<String> = b.robots.iter().map(u32::to_string).collect();
                return Err(anyhow!(
                    "robots {} cannot run on host {}: {}",
                    ids.join(", "),
                    b.host,
                    match (reason, st) {
                        (Some(r), _) => r,
                        (None, Some(st)) =>
                            format!("its bridge {} (its message is above)", describe(st)),
                        (None, None) => format!(
                            "the host did not start them within {} s",
                            limit.as_secs_f64()
                        ),
                    }
                ));
            }
            if plan.quiet {
                continue;
            }
            eprintln!(
                "orchestrator: robots {:?} run on host {} (bridge pid {})",
                b.robots,
                b.host,
                b.child.pid()
            );
        }
        Ok(me)
    }

    /// Whether `host` is one of the run's.
    pub fn has(&self, host: &str) -> bool {
        self.bridges.iter().any(|b| b.host == host)
    }

    /// The run's hosts.
    pub fn names(&self) -> Vec<&str> {
        self.bridges.iter().map(|b| b.host.as_str()).collect()
    }

    /// A bridge that exited with a failure (or was killed), if any: the run cannot go on.
    pub fn check(&mut self) -> Option<BridgeDown> {
        for b in &mut self.bridges {
            if let Some(st) = b.child.poll() {
                if st.success() {
                    continue;
                }
                let reason = b.link.wait_for(Duration::from_millis(200), |s| {
                    s.closed.then(|| s.reason.clone())
                });
                return Some(BridgeDown {
                    host: b.host.clone(),
                    pid: b.child.pid(),
                    status: st,
                    robots: b.robots.clone(),
                    reason: reason.flatten(),
                });
            }
        }
        None
    }

    /// Has `host` start robot `id`'s agent, a follower in `slot` (with one of the programs the
    /// host declares, if named); returns its handle once the host has started it.
    pub fn start_joiner(
        &mut self,
        host: &str,
        id: u32,
        slot: JoinSlot,
        program: Option<String>,
    ) -> anyhow::Result<ChildProcess> {
        let b = self
            .bridges
            .iter_mut()
            .find(|b| b.host == host)
            .ok_or_else(|| anyhow!("no host {host} in this run"))?;
        b.link.send(&Control::Join(Join {
            robot: id,
            leader: slot.leader,
            separation_m: slot.separation_m,
            bearing_deg: slot.bearing_deg,
            program,
        }));
        let started = b.link.wait_for(Duration::from_secs(10), |s| {
            let at = s.started.iter().position(|(r, _)| *r == id)?;
            s.started.remove(at).map(|(_, pid)| pid)
        });
        match started {
            Some(Ok(pid)) => {
                if !b.robots.contains(&id) {
                    b.robots.push(id);
                }
                Ok(ChildProcess::remote(
                    id,
                    RemoteAgent {
                        robot: id,
                        pid,
                        link: b.link.clone(),
                    },
                ))
            }
            Some(Err(why)) => Err(anyhow!("host {host}: {why}")),
            None => Err(anyhow!("host {host} did not start it within 10 s")),
        }
    }

    /// Stops every bridge: each has its host stop what is left of the run and remove its
    /// services, then exits. One whose host has not confirmed within [`HOST_CONFIRMS`] is told
    /// again (SIGTERM) and quits at once (the daemon stops the run's agents when its bridge
    /// goes); SIGKILL after `grace` (or at once, once `give_up()` holds).
    pub fn shutdown_unless(&mut self, grace: Duration, mut give_up: impl FnMut() -> bool) {
        for b in &mut self.bridges {
            b.link.send(&Control::End);
        }
        for b in &mut self.bridges {
            // One that ended already was reported then.
            if b.child.poll().is_some() {
                b.link.stdin.lock().expect("not poisoned").take();
                continue;
            }
            let st = match b.child.wait_for_unless(HOST_CONFIRMS, &mut give_up) {
                Some(st) => st,
                None => b.child.shutdown_unless(grace, &mut give_up),
            };
            if !st.success() && st.code() != Some(BridgeExit::HostLost as i32) {
                eprintln!(
                    "orchestrator: the bridge to host {} {} on the way out",
                    b.host,
                    describe(st)
                );
            }
            b.link.stdin.lock().expect("not poisoned").take();
        }
    }
}
