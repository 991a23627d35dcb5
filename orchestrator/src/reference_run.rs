//! The single-process run (`orchestrator simulate`): the tick core driven by function calls.
//!
//! It drives the same [`TickCore`] and [`Agent`]s as the plant and agent processes, in the same
//! order, with no IPC in between, so the co-simulation's logs equal this run's byte for byte.
//! Joins and leaves, which `simulate` never has, can be replayed at the boundaries a
//! co-simulation's `membership.csv` names ([`ReferenceRun::join`], [`ReferenceRun::leave`],
//! [`ReferenceRun::boundary`]): the tests' reference of a run with joiners.

use agents::{ControlError, Share};
use lockstep::log::TrajectoryRow;
use lockstep::{Agent, Change, JoinRequest, Leave, Refusal, RobotMeasurement, TickCore, TickRows};
use plant::NumericalFault;
use rayon::prelude::*;
use scenario::{build_controller, Scenario};

/// Why the run stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A controller could not act.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// A state or a command went out of bounds (see [`plant::sanity`]).
    #[error(transparent)]
    Numerical(#[from] NumericalFault),
}

/// The pid a command of this process claims: any will do, no robot has an owner here.
const IN_PROCESS: u32 = 0;

/// A whole run in one process.
pub struct ReferenceRun {
    core: TickCore,
    /// Every robot's agent, in robot-id order.
    agents: Vec<Agent>,
    /// What each robot shares at the current tick, by id.
    shares: Vec<Share>,
    /// The current tick's measurements (a buffer reused every tick).
    frame: Vec<RobotMeasurement>,
    /// A large run's commands of the current tick, in robot-id order (see `control`).
    commands: Vec<Result<lockstep::Command, ControlError>>,
    rows: TickRows,
    /// The agents of joins asked for and not yet admitted.
    joining: Vec<Agent>,
}

impl ReferenceRun {
    /// The run of a validated, resolved scenario, at tick 0.
    pub fn new(scenario: &Scenario) -> Self {
        let mut robots: Vec<_> = scenario.robots.iter().collect();
        robots.sort_by_key(|r| r.id);
        let agents = robots
            .into_iter()
            .map(|r| Agent::new(r.id, build_controller(scenario, r), scenario.link))
            .collect();
        let slots = scenario.robots.iter().map(|r| r.id).max().unwrap_or(0) as usize + 1;
        Self {
            core: TickCore::new(&scenario.plant_config(), scenario::MAX_ROBOT_ID + 1),
            agents,
            shares: vec![Share::default(); slots],
            frame: Vec::with_capacity(slots),
            commands: Vec::new(),
            rows: TickRows::default(),
            joining: Vec::new(),
        }
    }

    /// Asks for follower `request.robot`, run by `agent`, to join at the next
    /// [`boundary`](Self::boundary) (it says its hello at once).
    pub fn join(&mut self, request: JoinRequest, agent: Agent) -> Result<(), Refusal> {
        let robot = request.robot;
        self.core.request_join(request, std::time::Instant::now())?;
        self.core.hello(robot, IN_PROCESS);
        self.joining.push(agent);
        Ok(())
    }

    /// Asks for `robot` to leave after the current tick (at the boundary after it).
    pub fn leave(&mut self, robot: u32) -> Result<Leave, Refusal> {
        self.core.request_leave(robot, false)
    }

    /// The boundary before the current tick: applies the joins and leaves that are due, as the
    /// plant does, and returns them.
    pub fn boundary(&mut self) -> Vec<Change> {
        let changes = self.core.boundary(std::time::Instant::now());
        for c in &changes {
            match *c {
                Change::Joined { robot, .. } => {
                    if let Some(i) = self.joining.iter().position(|a| a.robot() == robot) {
                        let agent = self.joining.remove(i);
                        let at = self.agents.partition_point(|a| a.robot() < robot);
                        self.agents.insert(at, agent);
                        if self.shares.len() <= robot as usize {
                            self.shares.resize(robot as usize + 1, Share::default());
                        }
                    }
                }
                Change::Left { robot } => self.agents.retain(|a| a.robot() != robot),
                Change::JoinDropped { robot, .. } => self.joining.retain(|a| a.robot() != robot),
                Change::Relinked { .. } => {}
            }
        }
        changes
    }

    /// The next tick to run.
    pub fn tick(&self) -> u64 {
        self.core.tick()
    }

    /// Runs one tick and appends its trajectory rows, in robot-id order, to `rows`. Returns
    /// whether there are more ticks.
    pub fn step(&mut self, rows: &mut Vec<TrajectoryRow>) -> Result<bool, RunError> {
        let mut tick = std::mem::take(&mut self.rows);
        tick.clear();
        let more = self.step_logged(&mut tick);
        rows.append(&mut tick.trajectory);
        self.rows = tick;
        more
    }

    /// Runs one tick (docs/model.md §7) and appends its rows to every log's list in `rows`.
    /// Returns whether there are more ticks.
    pub fn step_logged(&mut self, rows: &mut TickRows) -> Result<bool, RunError> {
        self.measure()?;
        self.control()?;
        Ok(self.core.finish(rows)?)
    }

    /// Step 1 of the current tick: every robot's measurements, of states that are sane.
    pub fn measure(&mut self) -> Result<(), NumericalFault> {
        self.core.measure().map(|_| ())
    }

    /// Steps 2 and 3 of the current tick: every robot's share, then every agent's step with
    /// its leader's share, each command handed to the core.
    pub fn control(&mut self) -> Result<(), ControlError> {
        let (k, t) = (self.core.tick(), self.core.t());
        self.frame.clear();
        self.frame.extend_from_slice(self.core.frame());
        for (agent, m) in self.agents.iter().zip(&self.frame) {
            self.shares[m.robot as usize] = agent.share(k, m);
        }
        // Each controller reads only its own state, its measurement and its leader's share of
        // this tick: a large run steps them on every thread, with the same results, and the
        // commands are accepted in robot-id order (plant::parallel).
        let shares = &self.shares;
        let step = |(agent, m): (&mut Agent, &RobotMeasurement)| {
            debug_assert_eq!(agent.robot(), m.robot);
            let leader_share = Agent::leader(m).map(|l| shares[l as usize]);
            agent.step(k, t, m, leader_share)
        };
        // In one process there are no hellos, so no robot has an owner to check.
        let accept = "an agent answers its own robot's current tick once";
        if plant::parallel::is_parallel(self.agents.len()) {
            // Into a buffer kept across ticks: no allocation per tick.
            self.commands.clear();
            self.commands.par_extend(
                self.agents
                    .par_iter_mut()
                    .zip(self.frame.par_iter())
                    .map(step),
            );
            for command in self.commands.drain(..) {
                self.core.accept(command?, IN_PROCESS).expect(accept);
            }
        } else {
            for pair in self.agents.iter_mut().zip(&self.frame) {
                self.core.accept(step(pair)?, IN_PROCESS).expect(accept);
            }
        }
        Ok(())
    }

    /// Ends the current tick: its rows into `rows`, then step 4 (except at the last tick).
    /// Returns whether there are more ticks.
    pub fn finish(&mut self, rows: &mut TickRows) -> Result<bool, NumericalFault> {
        self.core.finish(rows)
    }
}
