//! Supervision of a running co-simulation: child processes, the plant's status and membership
//! events, pacing, the requests of `add-follower` and `remove`, and every way a run can end.

use std::path::Path;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use bus_types::codes::{
    ControlKind, EventKind, OrchestratorExit, Phase, PlantExit, ReplyStatus, RequestKind,
};
use bus_types::PlantStatus;
use bus_types::{PlantControl, PlantEvent, Reply, Request, NO_ROBOT};
use scenario::generated_friction;
use scenario::Scenario;

use crate::cosim::children::{describe, ChildProcess, Role};
use crate::cosim::launcher::Launcher;
use crate::cosim::membership::{Membership, State};
use crate::cosim::simbus::SimBus;
use crate::interrupt::Interrupts;
use crate::progress::{Pacing, Progress};
use crate::run_config::SpawnConfig;
use bus_types::JoinSlot;

/// How long children get to exit by themselves once told to.
pub const GRACE: Duration = Duration::from_secs(3);

/// How long a plant told to stop gets before it is sent SIGTERM.
const STOP_BY_SIGNAL: Duration = Duration::from_millis(500);
/// How long the plant's final status may take to be read after the plant exited.
const FINAL_STATUS_WAIT: Duration = Duration::from_millis(500);

/// How long a started follower may take to be admitted before it is dropped.
const JOIN_LIMIT: Duration = Duration::from_secs(15);

/// What ended the watch.
enum End {
    PlantExited(ExitStatus),
    TimedOut(PlantStatus),
    /// A child died: what messages call it ([`ChildProcess::whom`]), and how.
    ChildDied(String, ExitStatus),
    /// The bridge to another host ended mid-run.
    BridgeDown(crate::cosim::remote::BridgeDown),
    Interrupted,
}

/// Watches one running simulation.
pub struct Watch<'a> {
    bus: &'a mut SimBus,
    scenario: &'a Scenario,
    launcher: &'a Launcher,
    interrupts: &'a Interrupts,
    log: &'a Path,
    tick_timeout: Duration,
    realtime: Option<f64>,
    membership: Membership,
    status: PlantStatus,
    /// Whether the plant has published a status (its ports exist).
    plant_up: bool,
    /// Requests of tools that wait for the plant's ports.
    queued: Vec<Request>,
    /// The bridges to the other hosts of the run.
    hosts: &'a mut crate::cosim::remote::Hosts,
}

impl<'a> Watch<'a> {
    /// A watch over the simulation of `config`, logging into `log`.
    pub fn new(
        bus: &'a mut SimBus,
        config: &'a SpawnConfig,
        launcher: &'a Launcher,
        interrupts: &'a Interrupts,
        log: &'a Path,
        hosts: &'a mut crate::cosim::remote::Hosts,
    ) -> Self {
        let scenario = &config.run.scenario;
        Self {
            bus,
            scenario,
            launcher,
            interrupts,
            log,
            tick_timeout: config.tick_timeout,
            realtime: config.run.realtime,
            membership: Membership::new(scenario.robots.iter().map(|r| (r.id, r.leader))),
            status: PlantStatus::default(),
            plant_up: false,
            queued: Vec::new(),
            hosts,
        }
    }

    /// Watches until the run ends; returns the exit code and the message for the user. The
    /// message of a run that failed or was interrupted does not say what the log holds: the
    /// caller adds that once every process has stopped writing
    /// ([`crate::repair::keep_whole_ticks`]).
    pub fn run(
        &mut self,
        mut plant: Option<&mut ChildProcess>,
        agents: &mut Vec<ChildProcess>,
    ) -> (OrchestratorExit, String) {
        let progress = Progress::new(self.scenario.last_tick(), self.scenario.step);
        let mut pacing: Option<Pacing> = None;
        let mut permit = None;
        // Whether the plant has published a status: its control port exists from then on.
        let end = loop {
            if self.interrupts.count() > 0 {
                break End::Interrupted;
            }
            // Pace from the first tick on (the plant holds tick 0 until every agent is ready).
            if let Some(f) = self.realtime {
                let p = *pacing.get_or_insert_with(|| Pacing::new(f, self.scenario.step));
                let now = p.permitted_tick();
                if permit != Some(now) {
                    permit = Some(now);
                    let _ = self.bus.send_control(ControlKind::RunUntil, now);
                }
            }
            if let Some(s) = self.bus.latest_status() {
                self.status = s;
                self.plant_up = true;
            }
            progress.update(self.status.tick, self.status.active_robots as usize);
            if phase_of(&self.status) == Some(Phase::TimedOut) {
                break End::TimedOut(self.status);
            }
            match plant.as_deref_mut() {
                Some(p) => {
                    if let Some(st) = p.poll() {
                        break End::PlantExited(st);
                    }
                }
                None if phase_of(&self.status).is_some_and(Phase::is_over)
                    && agents.iter_mut().all(|a| a.poll().is_some()) =>
                {
                    break End::PlantExited(success());
                }
                None => {}
            }
            for e in self.bus.events() {
                self.on_event(&e, agents);
            }
            // A request that arrives before the plant has its ports waits for them: a control
            // message sent before its subscriber exists would be lost.
            self.queued.extend(self.bus.requests());
            if self.plant_up {
                for r in std::mem::take(&mut self.queued) {
                    self.on_request(&r, agents);
                }
            }
            // Before the agents: a bridge gone takes its host's agents' news with it.
            if let Some(down) = self.hosts.check() {
                break End::BridgeDown(down);
            }
            if let Some(end) = self.reap(agents) {
                break end;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        progress.finish();
        let result = self.conclude(end, plant, agents);
        self.answer_pending("the simulation ended");
        result
    }

    /// Turns the end of the watch into the exit code and the message.
    fn conclude(
        &mut self,
        end: End,
        plant: Option<&mut ChildProcess>,
        agents: &mut [ChildProcess],
    ) -> (OrchestratorExit, String) {
        match end {
            End::PlantExited(st) => {
                // Only a plant that exited by itself published a final status; one killed by a
                // signal did not, and waiting for it would only delay the message.
                if st.code().is_some() && !phase_of(&self.status).is_some_and(Phase::is_over) {
                    if let Some(s) = self.bus.final_status(FINAL_STATUS_WAIT) {
                        self.status = s;
                    }
                }
                let plant_pid = plant.as_ref().map_or(0, |p| p.pid());
                match st.code().map(PlantExit::try_from) {
                    Some(Ok(PlantExit::Finished)) => {
                        // A Ctrl-C now cuts the agents' grace short.
                        let (interrupts, seen) = (self.interrupts, self.interrupts.count());
                        for a in agents.iter_mut() {
                            if a.wait_for_unless(GRACE, || interrupts.count() > seen).is_none() {
                                eprintln!(
                                    "orchestrator: {} did not leave after the end; stopping it",
                                    a.whom()
                                );
                            }
                        }
                        (
                            OrchestratorExit::Ok,
                            format!(
                                "finished at tick {}; wrote {}",
                                self.status.tick,
                                self.log.display()
                            ),
                        )
                    }
                    Some(Ok(PlantExit::TimedOut)) => self.timed_out(agents),
                    // The plant published the fault (robot, tick, quantity) as it stopped.
                    Some(Ok(PlantExit::NumericalFault)) => (
                        OrchestratorExit::RunFailed,
                        format!(
                            "error: {}; the other processes were stopped",
                            fault_of(&self.status).map_or_else(
                                || format!("the plant (pid {plant_pid}) stopped the run on a numerical fault (its report of robot, tick and quantity did not reach the orchestrator; the plant's own message is above)"),
                                |f| f.to_string()
                            )
                        ),
                    ),
                    _ => (
                        OrchestratorExit::RunFailed,
                        format!(
                            "error: the plant (pid {plant_pid}) {}; the other processes were stopped",
                            describe(st)
                        ),
                    ),
                }
            }
            End::TimedOut(status) => {
                self.status = status;
                self.timed_out(agents)
            }
            End::ChildDied(whom, st) => {
                let tick = self.stop_plant(plant);
                (
                    OrchestratorExit::RunFailed,
                    format!(
                        "error: {whom} {} at tick {tick}; the other processes were stopped",
                        describe(st)
                    ),
                )
            }
            End::BridgeDown(down) => {
                let tick = self.stop_plant(plant);
                (
                    OrchestratorExit::RunFailed,
                    format!(
                        "error: {} at tick {tick}; the other processes were stopped",
                        down.describe()
                    ),
                )
            }
            End::Interrupted => {
                eprintln!(
                    "orchestrator: interrupted; stopping the simulation (Ctrl-C again to kill it)"
                );
                let tick = self.stop_plant(plant);
                let done = match tick {
                    0 => "before tick 0".to_string(),
                    t => format!("after tick {}", t - 1),
                };
                (OrchestratorExit::Interrupted, format!("interrupted {done}"))
            }
        }
    }

    fn timed_out(&self, agents: &[ChildProcess]) -> (OrchestratorExit, String) {
        let robot = self.status.robot;
        let whom = agents
            .iter()
            .find(|a| a.role == Role::Robot(robot))
            .map_or(format!("robot {robot} (pid external)"), ChildProcess::whom);
        (
            OrchestratorExit::RunFailed,
            format!(
                "error: {whom} sent no command for tick {} within {} s; the other processes were stopped",
                self.status.tick,
                self.tick_timeout.as_secs_f64()
            ),
        )
    }

    /// Asks the plant to stop (it flushes the log and tells the agents), waits for it, and
    /// returns the tick it stopped at. A second Ctrl-C skips the wait.
    fn stop_plant(&mut self, plant: Option<&mut ChildProcess>) -> u64 {
        let _ = self.bus.request_stop();
        let first = self.interrupts.count();
        if let Some(p) = plant {
            let start = Instant::now();
            let (mut asked, mut termed) = (start, false);
            while p.poll().is_none() && start.elapsed() < GRACE {
                if self.interrupts.count() > first.max(1) {
                    p.kill();
                    break;
                }
                // A plant still starting may not have its control port yet: ask again, and
                // from STOP_BY_SIGNAL on, stop it by SIGTERM (it flushes the log the same way).
                if asked.elapsed() >= Duration::from_millis(100) {
                    let _ = self.bus.request_stop();
                    asked = Instant::now();
                }
                if !termed && start.elapsed() >= STOP_BY_SIGNAL {
                    p.signal(libc::SIGTERM);
                    termed = true;
                }
                if let Some(s) = self.bus.latest_status() {
                    self.status = s;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            p.shutdown(Duration::ZERO);
        }
        if let Some(s) = self.bus.latest_status() {
            self.status = s;
        }
        self.status.tick
    }

    /// Reaps agents that exited: a joiner that died in its handshake is dropped and the run
    /// goes on; an agent out of the simulation frees its id; an agent of a robot in the lockstep
    /// that died ends the run. A joiner not admitted in time, or an agent told to stop that does
    /// not, is killed.
    fn reap(&mut self, agents: &mut Vec<ChildProcess>) -> Option<End> {
        let mut i = 0;
        while i < agents.len() {
            let (role, whom) = (agents[i].role, agents[i].whom());
            let Role::Robot(id) = role else {
                i += 1;
                continue;
            };
            let state = self.membership.get(id).map(|m| m.state);
            let Some(st) = agents[i].poll() else {
                match state {
                    Some(State::Joining { nonce, since }) if since.elapsed() > JOIN_LIMIT => {
                        eprintln!(
                            "orchestrator: {whom} was not admitted within {JOIN_LIMIT:?}; dropped, the run goes on"
                        );
                        agents.remove(i).kill();
                        self.cancel_join(id, nonce, "it was not admitted in time");
                        continue;
                    }
                    Some(State::Gone { logged, since }) if since.elapsed() > GRACE => {
                        eprintln!(
                            "orchestrator: {whom} did not exit within {GRACE:?} of leaving the simulation; killed it"
                        );
                        agents.remove(i).kill();
                        self.release(id, logged);
                        continue;
                    }
                    _ => {}
                }
                i += 1;
                continue;
            };
            match state {
                Some(State::Joining { nonce, .. }) => {
                    eprintln!(
                        "orchestrator: {whom} {} during its handshake; dropped, the run goes on",
                        describe(st)
                    );
                    agents.remove(i);
                    self.cancel_join(id, nonce, &format!("its agent {}", describe(st)));
                    continue;
                }
                // Out of the simulation: its exit is expected, and its id is free now.
                Some(State::Gone { logged, .. }) => {
                    agents.remove(i);
                    self.release(id, logged);
                    continue;
                }
                None => {
                    agents.remove(i);
                    continue;
                }
                // An agent exits 0 when the plant ends the run; any other exit is a death.
                Some(_) if !st.success() => return Some(End::ChildDied(whom, st)),
                Some(_) => {}
            }
            i += 1;
        }
        None
    }

    /// Cancels the join of robot `id`, whose agent is gone (killed or dead), and answers its
    /// tool.
    fn cancel_join(&mut self, id: u32, nonce: u64, why: &str) {
        let _ = self.bus.send(PlantControl {
            kind: ControlKind::RemoveRobot.as_u32(),
            robot: id,
            ..PlantControl::default()
        });
        self.release(id, false);
        self.bus.reply(Reply::new(
            nonce,
            ReplyStatus::Failed,
            id,
            self.status.tick,
            &format!("robot {id} did not join: {why}"),
        ));
    }

    /// Robot `id` is out of the simulation (`logged`: the log has its rows). An agent still
    /// running for it is told to stop (`terminate`, else it stops by itself) and its id waits
    /// for it to exit ([`State::Gone`], see `reap`); without one, the id is free at once.
    /// Returns what it was.
    fn retire(
        &mut self,
        id: u32,
        logged: bool,
        terminate: bool,
        agents: &[ChildProcess],
    ) -> Option<crate::cosim::membership::Member> {
        match agents.iter().find(|a| a.role == Role::Robot(id)) {
            Some(a) => {
                if terminate {
                    a.signal(libc::SIGTERM);
                    a.signal(libc::SIGCONT);
                }
                self.membership.gone(id, logged)
            }
            None => self.release(id, logged),
        }
    }

    /// Robot `id`'s process is gone: frees what was made for it (its share services) and its
    /// id. Returns what it was.
    fn release(&mut self, id: u32, logged: bool) -> Option<crate::cosim::membership::Member> {
        self.bus.remove_share(id);
        self.membership.release(id, logged)
    }

    /// A membership change the plant made at a tick boundary.
    fn on_event(&mut self, e: &PlantEvent, agents: &[ChildProcess]) {
        let pid_of = |id: u32| {
            agents
                .iter()
                .find(|a| a.role == Role::Robot(id))
                .map_or("external".to_string(), |a| match a.host() {
                    Some(h) => format!("{} on host {h}", a.pid()),
                    None => a.pid().to_string(),
                })
        };
        match EventKind::try_from(e.kind) {
            Ok(EventKind::Joined) => {
                if let Some(m) = self.membership.get_mut(e.robot) {
                    if let State::Joining { nonce, .. } = m.state {
                        m.state = State::Active;
                        let text = format!(
                            "robot {} (pid {}) joined at tick {}, following robot {}",
                            e.robot,
                            pid_of(e.robot),
                            e.tick,
                            e.leader
                        );
                        eprintln!("orchestrator: {text}");
                        self.bus.reply(Reply::new(
                            nonce,
                            ReplyStatus::Done,
                            e.robot,
                            e.tick,
                            &text,
                        ));
                    }
                }
            }
            Ok(EventKind::JoinDropped) => {
                if let Some(State::Joining { nonce, .. }) =
                    self.membership.get(e.robot).map(|m| m.state)
                {
                    eprintln!(
                        "orchestrator: the plant dropped robot {}'s join; stopping its agent (pid {}), the run goes on",
                        e.robot,
                        pid_of(e.robot)
                    );
                    self.retire(e.robot, false, true, agents);
                    self.bus.reply(Reply::new(
                        nonce,
                        ReplyStatus::Failed,
                        e.robot,
                        e.tick,
                        &format!("robot {} did not join: the plant dropped it", e.robot),
                    ));
                }
            }
            Ok(EventKind::Left) => {
                let text = format!(
                    "robot {} left the simulation after tick {}",
                    e.robot,
                    e.tick.saturating_sub(1)
                );
                eprintln!("orchestrator: {text}");
                // Its agent saw its slot empty and exits by itself.
                if let Some(State::Leaving { nonce }) =
                    self.retire(e.robot, true, false, agents).map(|m| m.state)
                {
                    self.bus
                        .reply(Reply::new(nonce, ReplyStatus::Done, e.robot, e.tick, &text));
                }
            }
            Ok(EventKind::Relinked) => {
                eprintln!(
                    "orchestrator: robot {} follows robot {} from tick {} on",
                    e.robot, e.leader, e.tick
                );
                if let Some(m) = self.membership.get_mut(e.robot) {
                    m.leader = Some(e.leader);
                }
            }
            Err(unknown) => eprintln!("orchestrator: {unknown}"),
        }
    }

    /// A request of `add-follower` or `remove`.
    fn on_request(&mut self, r: &Request, agents: &mut Vec<ChildProcess>) {
        let refuse = |bus: &SimBus, text: String| {
            bus.reply(Reply::new(
                r.nonce,
                ReplyStatus::Refused,
                NO_ROBOT,
                0,
                &text,
            ));
        };
        match RequestKind::try_from(r.kind) {
            Ok(RequestKind::AddFollower) => {
                // Checked as a robot of the scenario is, by the same function.
                let pose = (r.has_pose != 0).then_some(scenario::PoseSpec {
                    x: r.pose[0],
                    y: r.pose[1],
                    theta_deg: r.pose[2],
                });
                let slot = Some((r.separation_m, r.bearing_deg));
                if let Some(h) = r.host().filter(|h| !self.hosts.has(h)) {
                    return refuse(
                        self.bus,
                        format!(
                            "no host {h} in this simulation (its hosts: {})",
                            match self.hosts.names() {
                                n if n.is_empty() => "none, every robot runs here".to_string(),
                                n => n.join(", "),
                            }
                        ),
                    );
                }
                let sanity = &self.scenario.plant.sanity;
                if let Err(e) = scenario::check_start(sanity, pose.as_ref(), slot) {
                    return refuse(self.bus, format!("the new follower's {e}"));
                }
                let id = match self.membership.add(r.leader, r.nonce) {
                    Ok(id) => id,
                    Err(e) => return refuse(self.bus, e.0),
                };
                if let Err(e) = self.start_joiner(id, r, agents) {
                    self.release(id, false);
                    self.bus.reply(Reply::new(
                        r.nonce,
                        ReplyStatus::Failed,
                        id,
                        self.status.tick,
                        &format!("cannot start robot {id}: {e:#}"),
                    ));
                }
            }
            Ok(RequestKind::Remove) => {
                let reassign = r.reassign != 0;
                if let Err(e) = self.membership.check_remove(r.robot, reassign) {
                    return refuse(self.bus, e.0);
                }
                if let Some(m) = self.membership.get_mut(r.robot) {
                    m.state = State::Leaving { nonce: r.nonce };
                }
                let _ = self.bus.send(PlantControl {
                    kind: ControlKind::RemoveRobot.as_u32(),
                    robot: r.robot,
                    reassign: reassign as u32,
                    ..PlantControl::default()
                });
            }
            Err(unknown) => refuse(self.bus, unknown.to_string()),
        }
    }

    /// Creates the new robot's share service, starts its agent and tells the plant.
    fn start_joiner(
        &mut self,
        id: u32,
        r: &Request,
        agents: &mut Vec<ChildProcess>,
    ) -> anyhow::Result<()> {
        self.bus.add_share(id)?;
        let own = r.command().map(|command| scenario::AgentCommand {
            command,
            program: None,
            env: Default::default(),
        });
        let join = JoinSlot {
            leader: r.leader,
            separation_m: r.separation_m,
            bearing_deg: r.bearing_deg,
        };
        let child = match r.host() {
            // On another host `command` holds the name of a program that host declares.
            Some(h) => {
                let program = r.command().and_then(|c| c.into_iter().next());
                self.hosts.start_joiner(&h, id, join, program)?
            }
            None => ChildProcess::spawn(
                Role::Robot(id),
                self.launcher.agent(id, Some(join), own.as_ref()),
                self.launcher.cpu,
            )?,
        };
        eprintln!(
            "orchestrator: starting {} to follow robot {} at {} m, {} deg",
            child.whom(),
            r.leader,
            r.separation_m,
            r.bearing_deg
        );
        let f = generated_friction(self.scenario.friction_seed, id);
        let sent = self.bus.send(PlantControl {
            kind: ControlKind::AddRobot.as_u32(),
            robot: id,
            leader: r.leader,
            separation_m: r.separation_m,
            bearing_rad: r.bearing_deg.to_radians(),
            has_pose: r.has_pose,
            pose: [r.pose[0], r.pose[1], r.pose[2].to_radians()],
            friction: f.to_array(),
            // Only this process's hello admits the robot: not a stray's, nor that of an
            // earlier agent of this id on its way out.
            pid: child.pid(),
            ..PlantControl::default()
        });
        if let Err(e) = sent {
            let mut child = child;
            child.kill();
            return Err(e.into());
        }
        agents.push(child);
        Ok(())
    }

    /// Answers every request still waiting.
    fn answer_pending(&mut self, why: &str) {
        for r in std::mem::take(&mut self.queued) {
            self.bus.reply(Reply::new(
                r.nonce,
                ReplyStatus::Failed,
                NO_ROBOT,
                self.status.tick,
                why,
            ));
        }
        for id in 0..bus_types::MAX_ROBOTS as u32 {
            let nonce = match self.membership.get(id).map(|m| m.state) {
                Some(State::Joining { nonce, .. }) | Some(State::Leaving { nonce }) => nonce,
                _ => continue,
            };
            self.bus.reply(Reply::new(
                nonce,
                ReplyStatus::Failed,
                id,
                self.status.tick,
                why,
            ));
        }
    }
}

/// The numerical fault a plant's last status reports, if any.
fn fault_of(s: &PlantStatus) -> Option<plant::NumericalFault> {
    Some(plant::NumericalFault {
        robot: s.robot,
        tick: s.tick,
        quantity: plant::Quantity::from_code(s.fault_quantity)?,
        value: s.fault_value,
        bound: (!s.fault_bound.is_nan()).then_some(s.fault_bound),
    })
}

/// The phase a status reports; `None` for a number no phase has.
fn phase_of(s: &PlantStatus) -> Option<Phase> {
    Phase::try_from(s.phase).ok()
}

fn success() -> ExitStatus {
    use std::os::unix::process::ExitStatusExt as _;
    ExitStatus::from_raw(0)
}
