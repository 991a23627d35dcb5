//! The single-process reference run: SPEC section 7, one tick in order, with no IPC.
//!
//! The co-simulation calls the same library code for every step (the plant's `measure` and
//! `step`, the controllers' `step`, the follower's end of the link, the row builder), so its log
//! must equal this one byte for byte.

use agents::{
    build_controller, ControlError, ControlOutput, Controller, LeaderShare, LinkReceiver,
    Observation, Scenario,
};
use nalgebra::Vector2;
use plant::log::{AdaptationRow, LinkRow, TrajectoryRow};
use plant::{Measurement, NumericalFault, Plant};

/// Why the reference run stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A controller could not act.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// A state or a command went out of bounds (see [`plant::sanity`]).
    #[error(transparent)]
    Numerical(#[from] NumericalFault),
}

/// The rows one tick adds to each log, in robot-id order.
#[derive(Debug, Default)]
pub struct TickRows {
    /// `trajectory.csv`.
    pub trajectory: Vec<TrajectoryRow>,
    /// `adaptation.csv`.
    pub adaptation: Vec<AdaptationRow>,
    /// `link.csv`: one row per follower.
    pub link: Vec<LinkRow>,
}

impl TickRows {
    /// Empties every list.
    pub fn clear(&mut self) {
        self.trajectory.clear();
        self.adaptation.clear();
        self.link.clear();
    }
}

/// A robot's answer at one tick: its measurement, its controller's output, and for a follower
/// its leader and the tick of the share it used.
struct Answer {
    id: u32,
    measurement: Measurement,
    out: ControlOutput,
    link: Option<(u32, Option<u64>)>,
}

/// A whole run in one process.
pub struct ReferenceRun {
    scenario: Scenario,
    plant: Plant,
    controllers: Vec<(u32, Box<dyn Controller>)>,
    /// Each robot's end of its link to its leader, by id.
    links: Vec<LinkReceiver>,
    tick: u64,
    measurements: Vec<Option<Measurement>>,
    voltages: Vec<Vector2<f64>>,
    answers: Vec<Answer>,
    rows: TickRows,
}

impl ReferenceRun {
    /// The run of a validated, resolved scenario, at tick 0.
    pub fn new(scenario: &Scenario) -> Self {
        let controllers = scenario
            .robots
            .iter()
            .map(|r| (r.id, build_controller(scenario, r)))
            .collect();
        let slots = scenario.robots.iter().map(|r| r.id).max().unwrap_or(0) as usize + 1;
        Self {
            plant: scenario.plant_config().plant(),
            scenario: scenario.clone(),
            controllers,
            links: (0..slots as u32)
                .map(|id| LinkReceiver::new(scenario.link, id))
                .collect(),
            tick: 0,
            measurements: vec![None; slots],
            voltages: vec![Vector2::zeros(); slots],
            answers: Vec::new(),
            rows: TickRows::default(),
        }
    }

    /// The next tick to run.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Runs tick `k` (SPEC section 7) and appends its trajectory rows, in robot-id order, to
    /// `rows`. Returns whether there are more ticks.
    pub fn step(&mut self, rows: &mut Vec<TrajectoryRow>) -> Result<bool, RunError> {
        let mut tick = std::mem::take(&mut self.rows);
        tick.clear();
        let more = self.step_logged(&mut tick);
        rows.append(&mut tick.trajectory);
        self.rows = tick;
        more
    }

    /// Runs tick `k` and appends its rows to every log's list in `rows`.
    pub fn step_logged(&mut self, rows: &mut TickRows) -> Result<bool, RunError> {
        self.measure()?;
        self.control(rows)?;
        Ok(self.integrate())
    }

    /// Step 1 of tick `k`: every robot's measurements at `t_k`, of states that are sane.
    pub fn measure(&mut self) -> Result<(), NumericalFault> {
        self.plant.check_states(self.tick)?;
        for (id, _) in &self.controllers {
            self.measurements[*id as usize] = self.plant.measure(*id);
        }
        Ok(())
    }

    /// Steps 2 and 3 of tick `k`: each controller computes `u_k` and updates its own state; the
    /// rows of tick `k` are appended to `rows` once every robot's voltages are known to be sane,
    /// as the plant process does.
    pub fn control(&mut self, rows: &mut TickRows) -> Result<(), RunError> {
        let k = self.tick;
        let t = k as f64 * self.scenario.step;
        self.answers.clear();
        for (id, controller) in &mut self.controllers {
            let m =
                self.measurements[*id as usize].expect("every controlled robot is in the plant");
            // What the leader sends at t_k, and what of it this follower has heard by now.
            let link = self.plant.robot(*id).and_then(|r| r.link).and_then(|l| {
                let lm = self.measurements[l.leader as usize]?;
                let (share, sent) =
                    self.links[*id as usize].receive(k, l.leader, LeaderShare::of(&lm.own), &m.own);
                Some((l.leader, share, sent))
            });
            let out = controller.step(&Observation::new(k, t, &m, link.map(|l| l.1)))?;
            self.voltages[*id as usize] = out.u;
            self.answers.push(Answer {
                id: *id,
                measurement: m,
                out,
                link: link.map(|(leader, _, sent)| (leader, sent)),
            });
        }
        for a in &self.answers {
            self.plant
                .check_voltages(a.id, k, [a.out.u[0], a.out.u[1]])?;
        }
        for a in &self.answers {
            let (u, d) = ([a.out.u[0], a.out.u[1]], &a.out.diagnostics);
            rows.trajectory
                .extend(self.plant.row(k, t, a.id, &a.measurement, u, d.e));
            rows.adaptation.push(AdaptationRow {
                tick: k,
                t,
                robot: a.id,
                w1_norm: d.w1_norm,
                w2_norm: d.w2_norm,
                rho_hat: d.rho_hat,
            });
            if let Some((leader, sent)) = a.link {
                rows.link.push(LinkRow {
                    tick: k,
                    t,
                    robot: a.id,
                    leader,
                    sent,
                });
            }
        }
        Ok(())
    }

    /// Step 4 of tick `k`: integrates over `[t_k, t_{k+1}]` and moves on to `k + 1`; skipped at
    /// the last tick. Returns whether there are more ticks.
    pub fn integrate(&mut self) -> bool {
        let k = self.tick;
        if self.scenario.last_tick() == Some(k) {
            return false;
        }
        let h = self.scenario.step;
        let voltages = &self.voltages;
        self.plant.step(k as f64 * h, h, |id| voltages[id as usize]);
        self.tick += 1;
        true
    }
}
