//! The registry of control laws a scenario can pick with `controller = "..."`.
//!
//! To add a law: implement [`Controller`], give it a name in [`crate::scenario::LAWS`], and build
//! it in [`build_controller`]. The co-simulation and the reference run both build controllers
//! here, so a new law runs in both unchanged.

use plant::ActuatorModel;

use crate::scenario::{RobotSpec, Scenario};
use agents::adaptation::AdaptiveVoltage;
use agents::follower::FollowerLaw;
use agents::leader::LeaderLaw;
use agents::rbf::RbfLayer;
use agents::Controller;

/// Builds the controller of `robot` at its first tick.
///
/// `robot` need not be one of `scenario.robots` (a follower joining a running simulation), but
/// the scenario gives the gains, network and step. The scenario must be validated.
pub fn build_controller(scenario: &Scenario, robot: &RobotSpec) -> Box<dyn Controller> {
    let model = ActuatorModel::new(&scenario.plant.body);
    let layer = RbfLayer::new(&scenario.rbf);
    let h = scenario.step;
    let use_nn =
        scenario.control.neural_network && robot.controller.as_deref() != Some("paper-no-nn");
    let voltage = |rates| {
        AdaptiveVoltage::new(
            layer.clone(),
            rates,
            model,
            h,
            use_nn,
            scenario.control.voltage_limit,
        )
    };
    // `paper` and `paper-no-nn` pick the leader or the follower law by role.
    match robot.slot() {
        None => Box::new(LeaderLaw::new(
            scenario.leader_gains,
            scenario.reference.clone(),
            h,
            voltage(scenario.leader_gains.rates()),
        )),
        Some(link) => Box::new(FollowerLaw::new(
            scenario.follower_gains,
            link.separation,
            link.bearing,
            scenario.plant.body.front_offset,
            h,
            voltage(scenario.follower_gains.rates()),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agents::{Observation, Share};
    use plant::{LeaderSensing, Measurement, OwnMeasurement};

    fn obs(k: u64, follower: bool) -> Observation {
        let t = k as f64 * 0.001;
        let m = Measurement {
            own: OwnMeasurement {
                x: -1.0 + t,
                y: 0.1 * t,
                theta: -0.5 + t,
                v: 2.0 + t,
                w: 0.3 - t,
            },
            sensed: follower.then_some(LeaderSensing {
                separation: 2.1 - t,
                bearing: 2.0 + 0.01 * t,
            }),
        };
        let share = follower.then_some(Share {
            v: 4.0,
            w: 0.5,
            theta: 0.1 + t,
        });
        Observation::new(k, t, &m, share)
    }

    /// A controller saved at a tick boundary and restored into a fresh one continues bit for bit.
    #[test]
    fn save_and_restore_continue_exactly() {
        let scenario = Scenario::load("wedge-s-curve").unwrap();
        for robot in &scenario.robots {
            let follower = robot.leader.is_some();
            let mut a = build_controller(&scenario, robot);
            for k in 0..50 {
                a.step(&obs(k, follower)).unwrap();
            }
            let saved = a.save();
            let mut b = build_controller(&scenario, robot);
            b.restore(&saved).unwrap();
            for k in 50..100 {
                let (x, y) = (
                    a.step(&obs(k, follower)).unwrap(),
                    b.step(&obs(k, follower)).unwrap(),
                );
                assert_eq!(x.u[0].to_bits(), y.u[0].to_bits());
                assert_eq!(x.u[1].to_bits(), y.u[1].to_bits());
                assert_eq!(x.diagnostics, y.diagnostics);
            }
            assert!(
                b.restore(&saved[1..]).is_err(),
                "a state of the wrong size is refused"
            );
        }
    }
}
