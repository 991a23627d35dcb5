//! The plant's side of docs/model.md §7: one tick, in order, for every runner.

use std::time::Instant;

use plant::{NumericalFault, Plant, PlantConfig};
use rayon::prelude::*;

use crate::command::{Command, RobotMeasurement};
use crate::log::{AdaptationRow, LinkRow, TrajectoryRow, WarningKind, WarningRow};
use crate::membership::{Change, Hello, JoinRequest, Leave, Membership, Refusal};
use crate::rows::TickRows;

/// Why a robot's command for a tick was not accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Rejection {
    /// The robot is not in the simulation.
    #[error("robot {robot} is not in the simulation")]
    NotInSimulation {
        /// The robot the command claims.
        robot: u32,
    },
    /// The command answers another tick.
    #[error("it answers tick {got} during tick {current}")]
    WrongTick {
        /// The tick it answers.
        got: u64,
        /// The tick being run.
        current: u64,
    },
    /// No tick is being measured (before tick 0, or between two ticks).
    #[error("no command is expected before tick {tick} is measured")]
    NotExpected {
        /// The next tick.
        tick: u64,
    },
    /// The robot already answered this tick.
    #[error("a second command for tick {tick}; the first one counts")]
    Duplicate {
        /// The tick.
        tick: u64,
    },
    /// Another process answers for the robot (see [`crate::membership`], "Owner").
    #[error("robot {robot} is answered for by pid {owner}, whose hello came first")]
    NotOwner {
        /// The robot the command claims.
        robot: u32,
        /// The pid that answers for it.
        owner: u32,
    },
}

/// The plant's side of the lockstep: the bodies, who is in the run, and where tick `k` is.
///
/// A driver runs, for every tick: [`boundary`](TickCore::boundary) (membership changes),
/// [`measure`](TickCore::measure) (step 1: the measurements it hands to the agents),
/// [`accept`](TickCore::accept) for every robot's [`Command`] (steps 2-3 happen in the agents),
/// and once [`missing`](TickCore::missing) is 0, [`finish`](TickCore::finish) (the log rows of
/// tick `k`, then step 4: integrate to `t_{k+1}`).
#[derive(Clone, Debug)]
pub struct TickCore {
    plant: Plant,
    step: f64,
    last_tick: Option<u64>,
    tick: u64,
    membership: Membership,
    /// The measurements of the current tick, in robot-id order.
    frame: Vec<RobotMeasurement>,
    /// The commands of the current tick, by robot id.
    commands: Vec<Option<Command>>,
    missing: usize,
    /// Between [`measure`](TickCore::measure) and [`finish`](TickCore::finish).
    measuring: bool,
    /// Whether each robot's law warned at the previous tick, by robot id (events are logged
    /// where this changes).
    warned: Vec<bool>,
}

impl TickCore {
    /// The run of `config` at tick 0; joins take ids below `id_limit`.
    pub fn new(config: &PlantConfig, id_limit: u32) -> Self {
        let plant = config.plant();
        Self {
            membership: Membership::new(&plant, id_limit),
            commands: vec![None; plant.ids().last().map_or(0, |m| *m as usize + 1)],
            frame: Vec::with_capacity(plant.ids().len()),
            plant,
            step: config.step,
            last_tick: config.last_tick,
            tick: 0,
            missing: 0,
            measuring: false,
            warned: vec![],
        }
    }

    /// The tick being run, `k`.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// `t_k = k h`, in s.
    pub fn t(&self) -> f64 {
        self.tick as f64 * self.step
    }

    /// Whether the current tick is the run's last.
    pub fn is_last(&self) -> bool {
        self.last_tick == Some(self.tick)
    }

    /// The bodies.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Ids of the robots in the run, ascending.
    pub fn ids(&self) -> &[u32] {
        self.plant.ids()
    }

    /// The robots of the start that have not said hello yet.
    pub fn awaiting_hello(&self) -> &[u32] {
        self.membership.awaiting_hello()
    }

    /// Process `pid` said hello for robot `robot` (see [`crate::membership`]).
    pub fn hello(&mut self, robot: u32, pid: u32) -> Hello {
        self.membership.hello(&self.plant, robot, pid)
    }

    /// The pid that answers for robot `robot`, if a hello made one.
    pub fn owner(&self, robot: u32) -> Option<u32> {
        self.membership.owner(robot)
    }

    /// Asks for a follower to join (see [`crate::membership`]).
    pub fn request_join(&mut self, request: JoinRequest, now: Instant) -> Result<(), Refusal> {
        self.membership.request_join(&self.plant, request, now)
    }

    /// Asks for `robot` to leave after the current tick (see [`crate::membership`]).
    pub fn request_leave(&mut self, robot: u32, reassign: bool) -> Result<Leave, Refusal> {
        self.membership
            .request_leave(&self.plant, robot, reassign, self.tick)
    }

    /// At the boundary before tick `k`: applies the membership changes that are due and
    /// returns every change since the last boundary.
    pub fn boundary(&mut self, now: Instant) -> Vec<Change> {
        self.membership.boundary(&mut self.plant, self.tick, now)
    }

    /// Step 1 of tick `k`: every robot's measurements at `t_k`, of states that are sane (see
    /// [`plant::sanity`]), in robot-id order.
    pub fn measure(&mut self) -> Result<&[RobotMeasurement], NumericalFault> {
        let k = self.tick;
        self.plant.check_states(k)?;
        if let Some(&max) = self.plant.ids().last() {
            if self.commands.len() <= max as usize {
                self.commands.resize(max as usize + 1, None);
            }
            if self.warned.len() <= max as usize {
                self.warned.resize(max as usize + 1, false);
            }
        }
        let (plant, membership) = (&self.plant, &self.membership);
        let measure = |&robot: &u32| {
            let measurement = plant.measure(robot).expect("an id of the plant");
            let leader = plant.leader_of(robot);
            RobotMeasurement {
                robot,
                measurement,
                leader,
                next_leader: leader.map(|l| membership.next_leader(plant, l, k)),
                owner: membership.owner(robot),
            }
        };
        // In robot-id order either way (plant::parallel).
        if plant::parallel::is_parallel(plant.ids().len()) {
            plant
                .ids()
                .par_iter()
                .map(measure)
                .collect_into_vec(&mut self.frame);
        } else {
            self.frame.clear();
            self.frame.extend(plant.ids().iter().map(measure));
        }
        for &robot in self.plant.ids() {
            self.commands[robot as usize] = None;
        }
        self.missing = self.frame.len();
        self.measuring = true;
        Ok(&self.frame)
    }

    /// The measurements of the current tick (after [`measure`](TickCore::measure)).
    pub fn frame(&self) -> &[RobotMeasurement] {
        &self.frame
    }

    /// Accepts a robot's command for the current tick, sent by process `pid`. Once a hello
    /// made a process the robot's owner (in a run over a bus, every robot has one from its
    /// first tick), only that process's commands count.
    pub fn accept(&mut self, command: Command, pid: u32) -> Result<(), Rejection> {
        let (robot, k) = (command.robot, self.tick);
        if self.plant.robot(robot).is_none() {
            return Err(Rejection::NotInSimulation { robot });
        }
        match self.membership.owner(robot) {
            Some(owner) if owner != pid => return Err(Rejection::NotOwner { robot, owner }),
            _ => {}
        }
        if command.tick != k {
            return Err(Rejection::WrongTick {
                got: command.tick,
                current: k,
            });
        }
        if !self.measuring {
            return Err(Rejection::NotExpected { tick: k });
        }
        let slot = &mut self.commands[robot as usize];
        if slot.is_some() {
            return Err(Rejection::Duplicate { tick: k });
        }
        *slot = Some(command);
        self.missing -= 1;
        Ok(())
    }

    /// How many robots have not answered the current tick.
    pub fn missing(&self) -> usize {
        self.missing
    }

    /// The first robot, by id, that has not answered the current tick.
    pub fn first_missing(&self) -> Option<u32> {
        self.frame
            .iter()
            .map(|m| m.robot)
            .find(|id| self.commands[*id as usize].is_none())
    }

    /// Ends tick `k` once every robot answered: checks every voltage (see [`plant::sanity`]),
    /// appends the rows of tick `k` to `rows` in robot-id order, and integrates every robot over
    /// `[t_k, t_{k+1}]` with `u_k` (step 4), except at the last tick. Returns whether there are
    /// more ticks.
    ///
    /// # Panics
    /// If a robot has not answered.
    pub fn finish(&mut self, rows: &mut TickRows) -> Result<bool, NumericalFault> {
        assert_eq!(
            self.missing, 0,
            "tick {}: a robot has not answered",
            self.tick
        );
        self.measuring = false;
        let (k, t, h) = (self.tick, self.t(), self.step);
        let commands = &self.commands;
        let command = |id: u32| {
            commands[id as usize]
                .as_ref()
                .expect("every robot answered")
        };
        for m in &self.frame {
            let u = command(m.robot).output.u;
            self.plant.check_voltages(m.robot, k, [u[0], u[1]])?;
        }
        for m in &self.frame {
            let c = command(m.robot);
            let (u, d) = (c.output.u, &c.output.diagnostics);
            let robot = self.plant.robot(m.robot).expect("measured this tick");
            rows.trajectory.push(TrajectoryRow {
                tick: k,
                t,
                robot: m.robot,
                state: robot.body.state,
                u: [u[0], u[1]],
                formation: self.plant.formation_error(m.robot, &m.measurement),
                e: d.e,
            });
            let nn = d.adaptation;
            rows.adaptation.push(AdaptationRow {
                tick: k,
                t,
                robot: m.robot,
                w1_norm: nn.map(|a| a.w1_norm),
                w2_norm: nn.map(|a| a.w2_norm),
                rho_hat: nn.map(|a| a.rho_hat),
            });
            let warns = d.warning.is_some();
            if let Some(was) = self.warned.get_mut(m.robot as usize) {
                if *was != warns {
                    *was = warns;
                    rows.warnings.push(WarningRow {
                        tick: k,
                        t,
                        robot: m.robot,
                        leader: m.measurement.sensed.and(m.leader),
                        event: if warns {
                            WarningKind::SeparationMismatch
                        } else {
                            WarningKind::SeparationMismatchEnd
                        },
                        separation: m.measurement.sensed.map(|s| s.separation),
                    });
                }
            }
            if let (Some(_), Some(slot)) = (m.measurement.sensed, robot.slot) {
                rows.link.push(LinkRow {
                    tick: k,
                    t,
                    robot: m.robot,
                    leader: slot.leader,
                    sent: c.heard,
                });
            }
        }
        if self.is_last() {
            return Ok(false);
        }
        self.plant.step(t, h, |id| command(id).output.u);
        self.tick += 1;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agents::{ControlOutput, Diagnostics};
    use nalgebra::Vector2;
    use plant::{Friction, PlantParams, PlantRobotConfig, Pose, Slot};

    fn config(last_tick: Option<u64>) -> PlantConfig {
        let robot = |id: u32, leader: Option<u32>| PlantRobotConfig {
            id,
            pose: Pose {
                x: -2.0 * id as f64,
                y: 0.0,
                theta: 0.0,
            },
            friction: Friction {
                mu1: 0.0,
                mu2: 0.0,
                mu3: 0.0,
                mu4: 0.0,
            },
            slot: leader.map(|leader| Slot {
                leader,
                separation: 2.0,
                bearing: std::f64::consts::PI,
            }),
        };
        PlantConfig {
            step: 0.001,
            last_tick,
            params: PlantParams::default(),
            robots: vec![robot(0, None), robot(2, Some(0))],
        }
    }

    fn command(tick: u64, robot: u32, u: f64) -> Command {
        Command {
            tick,
            robot,
            output: ControlOutput {
                u: Vector2::new(u, u),
                diagnostics: Diagnostics::default(),
            },
            heard: (robot == 2).then_some(tick),
        }
    }

    impl TickCore {
        /// Accepts a command from robot `robot`'s own agent, pid `1000 + robot`.
        fn accept_own(&mut self, c: Command) -> Result<(), Rejection> {
            let pid = 1000 + c.robot;
            self.accept(c, pid)
        }
    }

    #[test]
    fn a_command_counts_only_from_the_process_whose_hello_came_first() {
        let mut core = TickCore::new(&config(None), 64);
        assert_eq!(core.hello(0, 1000), Hello::News);
        assert_eq!(core.hello(0, 666), Hello::Refused { owner: 1000 });
        assert_eq!(core.hello(2, 1002), Hello::News);
        let frame = core.measure().unwrap();
        assert_eq!(
            frame.iter().map(|m| m.owner).collect::<Vec<_>>(),
            [Some(1000), Some(1002)],
            "the frame says who answers"
        );
        assert_eq!(
            core.accept(command(0, 0, 9.0), 666),
            Err(Rejection::NotOwner {
                robot: 0,
                owner: 1000
            })
        );
        assert_eq!(core.missing(), 2, "not counted");
        core.accept_own(command(0, 0, 1.0)).unwrap();
        core.accept_own(command(0, 2, 1.0)).unwrap();
        let mut rows = TickRows::default();
        core.finish(&mut rows).unwrap();
        assert_eq!(rows.trajectory[0].u, [1.0, 1.0], "the owner's voltages");
    }

    #[test]
    fn a_command_is_accepted_once_for_its_own_tick_while_the_tick_is_measured() {
        let mut core = TickCore::new(&config(None), 64);
        assert_eq!(
            core.accept_own(command(0, 0, 1.0)),
            Err(Rejection::NotExpected { tick: 0 })
        );
        assert_eq!(core.measure().unwrap().len(), 2);
        assert_eq!(
            core.accept_own(command(0, 1, 1.0)),
            Err(Rejection::NotInSimulation { robot: 1 })
        );
        assert_eq!(
            core.accept_own(command(3, 0, 1.0)),
            Err(Rejection::WrongTick { got: 3, current: 0 })
        );
        assert_eq!(core.first_missing(), Some(0));
        core.accept_own(command(0, 0, 1.0)).unwrap();
        assert_eq!(
            core.accept_own(command(0, 0, 2.0)),
            Err(Rejection::Duplicate { tick: 0 })
        );
        assert_eq!((core.missing(), core.first_missing()), (1, Some(2)));
        core.accept_own(command(0, 2, 1.0)).unwrap();
        assert_eq!(core.missing(), 0);
    }

    #[test]
    fn a_tick_logs_every_robot_in_id_order_then_integrates_except_at_the_last_tick() {
        let mut core = TickCore::new(&config(Some(1)), 64);
        let mut rows = TickRows::default();
        for k in 0..2 {
            let frame = core.measure().unwrap();
            assert_eq!(frame[1].leader, Some(0));
            assert!(frame[1].measurement.sensed.is_some());
            for id in [2, 0] {
                core.accept_own(command(k, id, 12.0)).unwrap();
            }
            assert_eq!(core.finish(&mut rows).unwrap(), k == 0);
        }
        assert_eq!(core.tick(), 1, "the last tick is not integrated");
        let order: Vec<_> = rows.trajectory.iter().map(|r| (r.tick, r.robot)).collect();
        assert_eq!(order, [(0, 0), (0, 2), (1, 0), (1, 2)]);
        assert_eq!(rows.adaptation.len(), 4);
        let links: Vec<_> = rows
            .link
            .iter()
            .map(|l| (l.tick, l.robot, l.sent))
            .collect();
        assert_eq!(links, [(0, 2, Some(0)), (1, 2, Some(1))], "followers only");
        assert!(rows.trajectory[0].formation.is_none());
        assert!(rows.trajectory[1].formation.is_some());
        // Tick 0 at rest, tick 1 after one step with positive voltages.
        assert_eq!(rows.trajectory[0].state.v, 0.0);
        assert!(rows.trajectory[2].state.v > 0.0);
        assert_eq!(rows.trajectory[2].t, 0.001);
    }

    #[test]
    fn a_warning_is_an_event_where_it_begins_and_where_it_ends() {
        let mut core = TickCore::new(&config(None), 64);
        let mut rows = TickRows::default();
        // Robot 2 warns at ticks 1 and 2, and again at 4.
        for k in 0..6 {
            core.measure().unwrap();
            core.accept_own(command(k, 0, 1.0)).unwrap();
            let mut c = command(k, 2, 1.0);
            if [1, 2, 4].contains(&k) {
                c.output.diagnostics.warning = Some(agents::Warning::SeparationMismatch);
            }
            core.accept_own(c).unwrap();
            core.finish(&mut rows).unwrap();
        }
        let warnings: Vec<_> = rows
            .warnings
            .iter()
            .map(|e| (e.tick, e.robot, e.leader, e.event))
            .collect();
        use WarningKind::*;
        assert_eq!(
            warnings,
            [
                (1, 2, Some(0), SeparationMismatch),
                (3, 2, Some(0), SeparationMismatchEnd),
                (4, 2, Some(0), SeparationMismatch),
                (5, 2, Some(0), SeparationMismatchEnd),
            ]
        );
        assert!(rows.warnings.iter().all(|e| e.separation.is_some()));
    }

    #[test]
    fn a_voltage_beyond_its_bound_stops_the_tick_before_any_row() {
        let mut core = TickCore::new(&config(None), 64);
        let mut rows = TickRows::default();
        core.measure().unwrap();
        core.accept_own(command(0, 0, 1.0)).unwrap();
        core.accept_own(command(0, 2, f64::NAN)).unwrap();
        let fault = core.finish(&mut rows).unwrap_err();
        assert_eq!((fault.robot, fault.tick), (2, 0));
        assert!(rows.is_empty());
    }

    #[test]
    fn a_joiner_is_measured_and_awaited_from_its_first_tick() {
        let mut core = TickCore::new(&config(None), 64);
        let mut rows = TickRows::default();
        let now = Instant::now();
        for id in [0, 2] {
            core.hello(id, 1000 + id);
        }
        assert!(core.awaiting_hello().is_empty());
        core.measure().unwrap();
        core.accept_own(command(0, 0, 1.0)).unwrap();
        core.accept_own(command(0, 2, 1.0)).unwrap();
        core.finish(&mut rows).unwrap();
        core.request_join(
            crate::JoinRequest {
                robot: 5,
                slot: Slot {
                    leader: 2,
                    separation: 2.0,
                    bearing: 2.0,
                },
                friction: Friction {
                    mu1: 0.1,
                    mu2: 0.1,
                    mu3: 0.1,
                    mu4: 0.1,
                },
                pose: None,
                agent: None,
            },
            now,
        )
        .unwrap();
        core.hello(5, 1005);
        assert_eq!(
            core.boundary(now),
            [Change::Joined {
                robot: 5,
                leader: 2
            }]
        );
        let ids: Vec<u32> = core.measure().unwrap().iter().map(|m| m.robot).collect();
        assert_eq!(ids, [0, 2, 5]);
        assert_eq!(core.missing(), 3);
        assert_eq!(core.first_missing(), Some(0));
    }
}
