//! How a run ends: every [`Ending`] of the watch turned into the orchestrator's exit code and
//! the message for the user, with the plant stopped in order first where it still runs.

use std::process::ExitStatus;
use std::time::{Duration, Instant};

use bus_types::codes::{OrchestratorExit, PlantExit};
use bus_types::PlantStatus;

use super::{fault_of, phase_of, Watch, FINAL_STATUS_WAIT, GRACE, STOP_BY_SIGNAL};
use crate::cosim::children::{describe, ChildProcess};
use bus_types::codes::Phase;

/// What ended the watch.
pub(super) enum Ending {
    /// The plant exited, with this status.
    PlantExited(ExitStatus),
    /// The plant reported a robot that did not answer in time.
    TimedOut(PlantStatus),
    /// A child died: what messages call it ([`ChildProcess::whom`]), and how.
    ChildDied(String, ExitStatus),
    /// The bridge to another host ended mid-run.
    BridgeDown(crate::cosim::remote::BridgeDown),
    /// Ctrl-C or SIGTERM.
    Interrupted,
}

impl Watch<'_> {
    /// Turns the end of the watch into the exit code and the message.
    pub(super) fn conclude(
        &mut self,
        end: Ending,
        plant: Option<&mut ChildProcess>,
        agents: &mut [ChildProcess],
    ) -> (OrchestratorExit, String) {
        match end {
            Ending::PlantExited(st) => {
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
            Ending::TimedOut(status) => {
                self.status = status;
                self.timed_out(agents)
            }
            Ending::ChildDied(whom, st) => {
                let tick = self.stop_plant(plant);
                (
                    OrchestratorExit::RunFailed,
                    format!(
                        "error: {whom} {} at tick {tick}; the other processes were stopped",
                        describe(st)
                    ),
                )
            }
            Ending::BridgeDown(down) => {
                let tick = self.stop_plant(plant);
                (
                    OrchestratorExit::RunFailed,
                    format!(
                        "error: {} at tick {tick}; the other processes were stopped",
                        down.describe()
                    ),
                )
            }
            Ending::Interrupted => {
                eprintln!(
                    "orchestrator: interrupted; stopping the simulation (Ctrl-C again to kill it)"
                );
                let tick = self.stop_plant(plant);
                (OrchestratorExit::Interrupted, interrupted(tick))
            }
        }
    }

    fn timed_out(&self, agents: &[ChildProcess]) -> (OrchestratorExit, String) {
        let robot = self.status.robot;
        let whom = agents
            .iter()
            .find(|a| a.runs(robot))
            .map_or(format!("robot {robot} (pid external)"), ChildProcess::whom);
        (
            OrchestratorExit::RunFailed,
            timed_out(&whom, self.status.tick, self.tick_timeout),
        )
    }

    /// Asks the plant to stop (it flushes the log and tells the agents), waits for it, and
    /// returns the tick it stopped at. A second Ctrl-C skips the wait.
    pub(super) fn stop_plant(&mut self, plant: Option<&mut ChildProcess>) -> u64 {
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
}

/// The message of a run interrupted when the plant was at `tick`: the last tick it finished.
fn interrupted(tick: u64) -> String {
    match tick {
        0 => "interrupted before tick 0".to_string(),
        t => format!("interrupted after tick {}", t - 1),
    }
}

/// The message of a run that `whom` stalled at `tick`, given the tick timeout.
fn timed_out(whom: &str, tick: u64, timeout: Duration) -> String {
    format!(
        "error: {whom} sent no command for tick {tick} within {} s; the other processes were stopped",
        timeout.as_secs_f64()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_interrupted_run_names_the_last_tick_it_finished() {
        assert_eq!(interrupted(0), "interrupted before tick 0");
        assert_eq!(interrupted(1), "interrupted after tick 0");
        assert_eq!(interrupted(20_000), "interrupted after tick 19999");
    }

    #[test]
    fn a_stalled_run_names_the_robot_the_tick_and_the_timeout() {
        assert_eq!(
            timed_out("robot 2 (pid 4121)", 17, Duration::from_millis(2500)),
            "error: robot 2 (pid 4121) sent no command for tick 17 within 2.5 s; the other processes were stopped"
        );
    }
}
