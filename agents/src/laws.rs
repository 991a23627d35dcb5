//! The registry of control laws a scenario can pick with `controller = "..."`.
//!
//! To add a law: implement [`Controller`], give it a name in [`crate::scenario::LAWS`], and build
//! it in [`build_controller`]. The co-simulation and the reference run both build controllers
//! here, so a new law runs in both unchanged.

use plant::ActuatorModel;

use crate::adaptation::AdaptiveVoltage;
use crate::controller::Controller;
use crate::follower::FollowerLaw;
use crate::leader::LeaderLaw;
use crate::rbf::RbfLayer;
use crate::scenario::{RobotSpec, Scenario};

/// Builds the controller of `robot` at its first tick.
///
/// `robot` need not be one of `scenario.robots` (a follower joining a running simulation), but
/// the scenario gives the gains, network and step. The scenario must be validated.
pub fn build_controller(scenario: &Scenario, robot: &RobotSpec) -> Box<dyn Controller> {
    let model = ActuatorModel::new(&scenario.plant.body);
    let layer = RbfLayer::new(&scenario.rbf);
    let h = scenario.step;
    let voltage = |rates| {
        AdaptiveVoltage::new(
            layer.clone(),
            rates,
            model,
            h,
            scenario.control.neural_network,
            scenario.control.voltage_limit,
        )
    };
    // Only the paper's laws exist so far: `paper` picks by role.
    match robot.link() {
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
