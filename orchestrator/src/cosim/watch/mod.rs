//! Supervision of a running co-simulation: the run loop over the child processes, the plant's
//! status and membership events, and pacing (here); what it does with an agent that exits or
//! overstays ([`reaping`]); the requests of `add-follower` and `remove` and the membership
//! events that answer them ([`requests`]); and every way a run ends ([`ending`]).

mod ending;
mod reaping;
mod requests;

use std::path::Path;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

use bus_types::codes::{ControlKind, OrchestratorExit, Phase};
use bus_types::PlantStatus;
use bus_types::Request;
use scenario::Scenario;

use crate::cosim::children::{describe, ChildProcess};
use crate::cosim::launcher::Launcher;
use crate::cosim::roster::Roster;
use crate::cosim::simbus::SimBus;
use crate::interrupt::Interrupts;
use crate::progress::{Pacing, Progress};
use crate::run_config::SpawnConfig;
use ending::Ending;
use reaping::{Exited, Running};

/// How long children get to exit by themselves once told to.
pub const GRACE: Duration = Duration::from_secs(3);

/// How long a plant told to stop gets before it is sent SIGTERM.
const STOP_BY_SIGNAL: Duration = Duration::from_millis(500);
/// How long the plant's final status may take to be read after the plant exited.
const FINAL_STATUS_WAIT: Duration = Duration::from_millis(500);

/// How long a started follower may take to be admitted before it is dropped.
const JOIN_LIMIT: Duration = Duration::from_secs(15);

/// Every how many turns of the watch loop (5 ms apart) the robots of the agents still running
/// are looked at (a joiner not admitted within [`JOIN_LIMIT`], a leaver past [`GRACE`]):
/// seconds-long limits need no 5 ms look, and a look at every robot of a 10,000-robot run
/// every turn cost the lockstep 3 % of the machine. An agent's exit is seen every turn.
const LOOK_EVERY: u64 = 20;

/// Watches one running simulation.
pub struct Watch<'a> {
    bus: &'a mut SimBus,
    scenario: &'a Scenario,
    launcher: &'a Launcher,
    interrupts: &'a Interrupts,
    log: &'a Path,
    tick_timeout: Duration,
    realtime: Option<f64>,
    roster: Roster,
    status: PlantStatus,
    /// Whether the plant has published a status (its ports exist).
    plant_up: bool,
    /// Requests of tools that wait for the plant's ports.
    queued: Vec<Request>,
    /// Turns of the watch loop so far: the robots of running agents are looked at every
    /// [`LOOK_EVERY`] turns.
    turns: u64,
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
            roster: Roster::new(
                config.capacity.robots,
                scenario.robots.iter().map(|r| (r.id, r.leader)),
            ),
            status: PlantStatus::default(),
            plant_up: false,
            queued: Vec::new(),
            turns: 0,
            hosts,
        }
    }

    /// Starts the watch from the plant's first status, read before the agents started
    /// ([`crate::cosim::simbus::SimBus::first_status`]).
    pub fn with_first_status(mut self, status: Option<PlantStatus>) -> Self {
        if let Some(s) = status {
            self.status = s;
            self.plant_up = true;
        }
        self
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
                break Ending::Interrupted;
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
                break Ending::TimedOut(self.status);
            }
            match plant.as_deref_mut() {
                Some(p) => {
                    if let Some(st) = p.poll() {
                        break Ending::PlantExited(st);
                    }
                }
                None if phase_of(&self.status).is_some_and(Phase::is_over)
                    && agents.iter_mut().all(|a| a.poll().is_some()) =>
                {
                    break Ending::PlantExited(success());
                }
                None => {}
            }
            for e in self.bus.events() {
                self.on_event(&e, agents);
            }
            // The shares of agents still starting, and of joiners, once they hold them.
            self.bus.release_held_shares();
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
                break Ending::BridgeDown(down);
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

    /// Reaps agents that exited and kills those overdue, as [`reaping`] decides for each of
    /// the robots an agent runs: a joiner that died in its handshake is dropped and the run goes
    /// on; an agent whose robots are all out of the simulation frees their ids; an agent of a
    /// robot in the lockstep that died ends the run, naming the process and every robot it ran.
    fn reap(&mut self, agents: &mut Vec<ChildProcess>) -> Option<Ending> {
        self.turns += 1;
        let look = self.turns.is_multiple_of(LOOK_EVERY);
        let mut i = 0;
        while i < agents.len() {
            if agents[i].robots().is_empty() {
                i += 1;
                continue;
            }
            // The roster changes only on this thread: its states read after the poll are the
            // ones before it.
            let exited = agents[i].poll();
            if exited.is_none() && !look {
                i += 1;
                continue;
            }
            let robots = agents[i].robots().to_vec();
            let whom = agents[i].whom();
            let states: Vec<_> = robots
                .iter()
                .map(|id| self.roster.get(*id).map(|m| m.state))
                .collect();
            let Some(st) = exited else {
                let now = Instant::now();
                let verdicts: Vec<Running> =
                    states.iter().map(|s| reaping::running(*s, now)).collect();
                // A joiner handed to a group: the group runs on without it.
                if let Some((at, nonce)) = reaping::overdue_joiner_of_group(&verdicts) {
                    let id = robots[at];
                    eprintln!(
                        "orchestrator: robot {id} was not admitted within {JOIN_LIMIT:?}; dropped, {whom} runs on"
                    );
                    self.cancel_group_join(id, nonce, "it was not admitted in time");
                    i += 1;
                    continue;
                }
                match reaping::running_process(&verdicts) {
                    Running::Keep => i += 1,
                    Running::KillJoiner { nonce } => {
                        eprintln!(
                            "orchestrator: {whom} was not admitted within {JOIN_LIMIT:?}; dropped, the run goes on"
                        );
                        agents.remove(i).kill();
                        self.bus.cleanup_dead();
                        self.cancel_join(robots[0], nonce, "it was not admitted in time");
                    }
                    Running::KillLeaver { .. } => {
                        eprintln!(
                            "orchestrator: {whom} did not exit within {GRACE:?} of leaving the simulation; killed it"
                        );
                        agents.remove(i).kill();
                        self.bus.cleanup_dead();
                        for (id, v) in robots.iter().zip(&verdicts) {
                            if let Running::KillLeaver { logged } = v {
                                self.release(*id, *logged);
                            }
                        }
                    }
                }
                continue;
            };
            // An agent's node leaves dead nodes to this process (`Bus::for_one_of_many`): one
            // that did not end cleanly (killed, crashed) left its ports on the run's services,
            // counted against their limits until someone removes them.
            if st.code().is_none() {
                self.bus.cleanup_dead();
            }
            let verdicts: Vec<Exited> = states
                .iter()
                .map(|s| reaping::exited(*s, st.success()))
                .collect();
            if verdicts.contains(&Exited::EndRun) {
                return Some(Ending::ChildDied(whom, st));
            }
            if verdicts.contains(&Exited::Expected) {
                i += 1;
                continue;
            }
            agents.remove(i);
            for (&id, v) in robots.iter().zip(&verdicts) {
                match *v {
                    Exited::DropJoiner { nonce } => {
                        eprintln!(
                            "orchestrator: {whom} {} during its handshake; dropped, the run goes on",
                            describe(st)
                        );
                        self.cancel_join(id, nonce, &format!("its agent {}", describe(st)));
                    }
                    Exited::Release { logged } => {
                        self.release(id, logged);
                    }
                    Exited::Forget | Exited::EndRun | Exited::Expected => {}
                }
            }
        }
        None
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
