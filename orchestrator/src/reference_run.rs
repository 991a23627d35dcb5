//! The single-process reference run: SPEC section 7, one tick in order, with no IPC.
//!
//! The co-simulation calls the same library code for every step (the plant's `measure` and
//! `step`, the controllers' `step`, the row builder), so its log must equal this one byte for byte.

use agents::{build_controller, ControlError, Controller, LeaderShare, Observation, Scenario};
use nalgebra::Vector2;
use plant::log::{AdaptationRow, TrajectoryRow};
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

/// A whole run in one process.
pub struct ReferenceRun {
    scenario: Scenario,
    plant: Plant,
    controllers: Vec<(u32, Box<dyn Controller>)>,
    tick: u64,
    measurements: Vec<Option<Measurement>>,
    voltages: Vec<Vector2<f64>>,
    /// This tick's answers, in robot-id order.
    outputs: Vec<(u32, Measurement, agents::ControlOutput)>,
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
            tick: 0,
            measurements: vec![None; slots],
            voltages: vec![Vector2::zeros(); slots],
            outputs: Vec::new(),
        }
    }

    /// The next tick to run.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Runs tick `k` (SPEC section 7) and appends its rows, in robot-id order, to `rows`.
    /// Returns whether there are more ticks.
    pub fn step(&mut self, rows: &mut Vec<TrajectoryRow>) -> Result<bool, RunError> {
        self.measure()?;
        self.control(rows, None)?;
        Ok(self.integrate())
    }

    /// [`step`](Self::step), also appending each robot's adaptive estimates to `nn`.
    pub fn step_logged(
        &mut self,
        rows: &mut Vec<TrajectoryRow>,
        nn: &mut Vec<AdaptationRow>,
    ) -> Result<bool, RunError> {
        self.measure()?;
        self.control(rows, Some(nn))?;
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
    /// rows of tick `k` are appended to `rows` (and the adaptive estimates to `nn`) once every
    /// robot's voltages are known to be sane, as the plant process does.
    pub fn control(
        &mut self,
        rows: &mut Vec<TrajectoryRow>,
        mut nn: Option<&mut Vec<AdaptationRow>>,
    ) -> Result<(), RunError> {
        let k = self.tick;
        let t = k as f64 * self.scenario.step;
        self.outputs.clear();
        for (id, controller) in &mut self.controllers {
            let m =
                self.measurements[*id as usize].expect("every controlled robot is in the plant");
            let share = self
                .plant
                .robot(*id)
                .and_then(|r| r.link)
                .and_then(|l| self.measurements[l.leader as usize])
                .map(|lm| LeaderShare::of(&lm.own));
            let out = controller.step(&Observation::new(k, t, &m, share))?;
            self.voltages[*id as usize] = out.u;
            self.outputs.push((*id, m, out));
        }
        for (id, _, out) in &self.outputs {
            self.plant.check_voltages(*id, k, [out.u[0], out.u[1]])?;
        }
        for (id, m, out) in &self.outputs {
            rows.extend(
                self.plant
                    .row(k, t, *id, m, [out.u[0], out.u[1]], out.diagnostics.e),
            );
            if let Some(nn) = nn.as_deref_mut() {
                let d = &out.diagnostics;
                nn.push(AdaptationRow {
                    tick: k,
                    t,
                    robot: *id,
                    w1_norm: d.w1_norm,
                    w2_norm: d.w2_norm,
                    rho_hat: d.rho_hat,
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
