//! Every bus message to and from its domain type, the one conversion every runner shares: the
//! plant process, the agent runtime and the socket baseline.

use agents::{AdaptationDiagnostics, ControlOutput, Diagnostics, ReferenceSample, Warning};
use nalgebra::Vector2;
use plant::{LeaderSensing, Measurement, OwnMeasurement};

use crate::codes::CommandKind;
use crate::messages::{
    Command, RobotMeasurement, Share, HAS_ADAPTATION, HAS_E, HAS_VC, NO_ROBOT, NO_TICK,
    WARN_SEPARATION,
};
use crate::SCHEMA_VERSION;

fn id_or_none(id: Option<u32>) -> u32 {
    id.unwrap_or(NO_ROBOT)
}

fn some_id(id: u32) -> Option<u32> {
    (id != NO_ROBOT).then_some(id)
}

impl RobotMeasurement {
    /// The wire form of a robot's measurement at one tick.
    pub fn from_domain(m: &lockstep::RobotMeasurement) -> Self {
        let own = &m.measurement.own;
        let (has_leader, separation_m, bearing_rad) = match m.measurement.sensed {
            Some(s) => (1, s.separation, s.bearing),
            None => (0, 0.0, 0.0),
        };
        Self {
            active: 1,
            has_leader,
            leader: id_or_none(m.leader),
            next_leader: id_or_none(m.next_leader),
            owner_pid: m.owner.unwrap_or(0),
            _pad: 0,
            x_m: own.x,
            y_m: own.y,
            theta_rad: own.theta,
            v_mps: own.v,
            w_radps: own.w,
            separation_m,
            bearing_rad,
        }
    }

    /// The measurement of robot `robot` this entry carries.
    pub fn to_domain(&self, robot: u32) -> lockstep::RobotMeasurement {
        lockstep::RobotMeasurement {
            robot,
            measurement: Measurement {
                own: OwnMeasurement {
                    x: self.x_m,
                    y: self.y_m,
                    theta: self.theta_rad,
                    v: self.v_mps,
                    w: self.w_radps,
                },
                sensed: (self.has_leader != 0).then_some(LeaderSensing {
                    separation: self.separation_m,
                    bearing: self.bearing_rad,
                }),
            },
            leader: some_id(self.leader),
            next_leader: some_id(self.next_leader),
            owner: (self.owner_pid != 0).then_some(self.owner_pid),
        }
    }
}

impl Command {
    /// The wire form of a robot's answer, sent by process `pid`.
    pub fn from_domain(c: &lockstep::Command, pid: u32) -> Self {
        let d = &c.output.diagnostics;
        let nn = d.adaptation;
        let flag = |on: bool, f: u32| if on { f } else { 0 };
        Self {
            tick: c.tick,
            robot: c.robot,
            kind: CommandKind::Voltages as u32,
            pid,
            schema: SCHEMA_VERSION,
            u_r_v: c.output.u[0],
            u_l_v: c.output.u[1],
            e: d.e.unwrap_or_default(),
            vc: d.vc.unwrap_or_default(),
            w1_norm: nn.map_or(0.0, |a| a.w1_norm),
            w2_norm: nn.map_or(0.0, |a| a.w2_norm),
            rho_hat: nn.map_or(0.0, |a| a.rho_hat),
            heard_tick: c.heard.unwrap_or(NO_TICK),
            diagnostics: flag(d.e.is_some(), HAS_E)
                | flag(d.vc.is_some(), HAS_VC)
                | flag(nn.is_some(), HAS_ADAPTATION)
                | flag(
                    d.warning == Some(Warning::SeparationMismatch),
                    WARN_SEPARATION,
                ),
            _pad: 0,
        }
    }

    fn has(&self, flag: u32) -> bool {
        self.diagnostics & flag != 0
    }

    /// The answer a voltages command carries.
    pub fn to_domain(&self) -> lockstep::Command {
        lockstep::Command {
            tick: self.tick,
            robot: self.robot,
            output: ControlOutput {
                u: Vector2::new(self.u_r_v, self.u_l_v),
                diagnostics: Diagnostics {
                    e: self.has(HAS_E).then_some(self.e),
                    vc: self.has(HAS_VC).then_some(self.vc),
                    adaptation: self.has(HAS_ADAPTATION).then_some(AdaptationDiagnostics {
                        w1_norm: self.w1_norm,
                        w2_norm: self.w2_norm,
                        rho_hat: self.rho_hat,
                    }),
                    warning: self
                        .has(WARN_SEPARATION)
                        .then_some(Warning::SeparationMismatch),
                },
            },
            heard: (self.heard_tick != NO_TICK).then_some(self.heard_tick),
        }
    }
}

impl Share {
    /// The wire form of what robot `robot` shares at tick `tick`.
    pub fn from_domain(tick: u64, robot: u32, s: &agents::Share) -> Self {
        let r = s.reference.unwrap_or_default();
        Self {
            tick,
            robot,
            _pad: 0,
            v_mps: s.v,
            w_radps: s.w,
            theta_rad: s.theta,
            has_reference: u32::from(s.reference.is_some()),
            _pad2: 0,
            ref_tick: r.tick,
            x_r_m: r.x,
            y_r_m: r.y,
            theta_r_rad: r.theta,
            v_r_mps: r.v,
            w_r_radps: r.w,
        }
    }

    /// What the share carries.
    pub fn to_domain(&self) -> agents::Share {
        agents::Share {
            v: self.v_mps,
            w: self.w_radps,
            theta: self.theta_rad,
            reference: (self.has_reference != 0).then_some(ReferenceSample {
                tick: self.ref_tick,
                x: self.x_r_m,
                y: self.y_r_m,
                theta: self.theta_r_rad,
                v: self.v_r_mps,
                w: self.w_r_radps,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement(sensed: bool) -> lockstep::RobotMeasurement {
        lockstep::RobotMeasurement {
            robot: 3,
            measurement: Measurement {
                own: OwnMeasurement {
                    x: 0.1,
                    y: -2.0,
                    theta: 1.0 / 3.0,
                    v: 5.0,
                    w: -0.0,
                },
                sensed: sensed.then_some(LeaderSensing {
                    separation: 2.0,
                    bearing: -2.1,
                }),
            },
            leader: sensed.then_some(1),
            next_leader: sensed.then_some(0),
            owner: sensed.then_some(4121),
        }
    }

    #[test]
    fn a_measurement_survives_the_bus_bit_for_bit() {
        for sensed in [true, false] {
            let m = measurement(sensed);
            assert_eq!(RobotMeasurement::from_domain(&m).to_domain(3), m);
        }
    }

    #[test]
    fn a_command_and_a_share_survive_the_bus_bit_for_bit() {
        let c = lockstep::Command {
            tick: 7,
            robot: 2,
            output: ControlOutput {
                u: Vector2::new(1.0 / 7.0, -3e300),
                diagnostics: Diagnostics {
                    e: Some([1.0, -0.0, 3.0]),
                    vc: Some([0.5, 0.25]),
                    adaptation: Some(AdaptationDiagnostics {
                        w1_norm: 1e-300,
                        w2_norm: 2.0,
                        rho_hat: 0.1,
                    }),
                    warning: Some(Warning::SeparationMismatch),
                },
            },
            heard: Some(5),
        };
        let wire = Command::from_domain(&c, 42);
        assert_eq!((wire.pid, wire.schema), (42, SCHEMA_VERSION));
        assert_eq!(wire.to_domain(), c);
        let none = lockstep::Command { heard: None, ..c };
        assert_eq!(Command::from_domain(&none, 1).to_domain(), none);
        let mut quiet = c;
        quiet.output.diagnostics = Diagnostics::default();
        assert_eq!(Command::from_domain(&quiet, 1).to_domain(), quiet);
        let s = agents::Share {
            v: 4.0,
            w: -0.5,
            theta: 12.0,
            reference: None,
        };
        assert_eq!(Share::from_domain(7, 2, &s).to_domain(), s);
        let relayed = agents::Share {
            reference: Some(ReferenceSample {
                tick: 5,
                x: 1.0 / 3.0,
                y: -2.0,
                theta: 7.5,
                v: 5.0,
                w: -0.5,
            }),
            ..s
        };
        assert_eq!(Share::from_domain(7, 2, &relayed).to_domain(), relayed);
    }
}
