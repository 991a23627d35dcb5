//! One robot's side of a tick (docs/model.md §7, steps 2 and 3), the same in every runner.

use agents::{
    ControlError, Controller, LinkReceiver, LinkSettings, Observation, ReferenceSample, Share,
};

use crate::command::{Command, RobotMeasurement};

/// A robot's controller and its end of the link to its leader.
///
/// Per tick a runner calls [`share`](Agent::share) (what the robot sends its followers, before
/// it reads anything), then [`step`](Agent::step) with its leader's share of the same tick.
pub struct Agent {
    robot: u32,
    controller: Box<dyn Controller>,
    link: LinkReceiver,
    /// The newest sample of the root's reference the robot heard, which it relays.
    relay: Option<ReferenceSample>,
}

impl Agent {
    /// Robot `robot` run by `controller`; `link` is the scenario's `[link]` table.
    pub fn new(robot: u32, controller: Box<dyn Controller>, link: LinkSettings) -> Self {
        Self {
            robot,
            controller,
            link: LinkReceiver::new(link, robot),
            relay: None,
        }
    }

    /// The robot's id.
    pub fn robot(&self) -> u32 {
        self.robot
    }

    /// What the robot shares with its followers at tick `tick`: its own measured `v, w, theta`
    /// (Assumptions 2-3) and a sample of the root's reference: its own if its law owns the
    /// reference, else the newest it heard by the previous tick (one hop per tick, issue 16).
    pub fn share(&self, tick: u64, m: &RobotMeasurement) -> Share {
        let reference = self.controller.reference_sample(tick).or(self.relay);
        Share::of(&m.measurement.own, reference)
    }

    /// The leader whose share of this tick the robot needs before it can step: the leader it
    /// senses, if any.
    pub fn leader(m: &RobotMeasurement) -> Option<u32> {
        m.measurement.sensed.and(m.leader)
    }

    /// Steps 2 and 3 for this robot at tick `tick` (`t = t_k`): what it hears of `leader_share`
    /// through its link, its observation, its controller's step, its command.
    ///
    /// `leader_share` is the share the leader [`leader`](Agent::leader) sent at this tick; it is
    /// ignored for a robot that senses no leader.
    pub fn step(
        &mut self,
        tick: u64,
        t: f64,
        m: &RobotMeasurement,
        leader_share: Option<Share>,
    ) -> Result<Command, ControlError> {
        let heard = match (Self::leader(m), leader_share) {
            (Some(leader), Some(sent)) => {
                Some(self.link.receive(tick, leader, sent, &m.measurement.own))
            }
            _ => None,
        };
        let obs = Observation::new(tick, t, &m.measurement, heard.map(|h| h.0));
        if let Some(sample) = obs.relayed {
            if self.relay.is_none_or(|r| r.tick < sample.tick) {
                self.relay = Some(sample);
            }
        }
        let output = self.controller.step(&obs)?;
        Ok(Command {
            tick,
            robot: self.robot,
            output,
            heard: heard.and_then(|h| h.1),
        })
    }
}
