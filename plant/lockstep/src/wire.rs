//! Every bus message to and from its domain type, the one conversion every runner shares: the
//! plant process, the agent runtime and the socket baseline. The wire types are the protocol
//! crate's ([`bus_types`]), which knows nothing of the simulator's.

use agents::{AdaptationDiagnostics, ControlOutput, Diagnostics, ReferenceSample, Warning};
use bus_types::codes::CommandKind;
use bus_types::{
    HAS_ADAPTATION, HAS_E, HAS_VC, NO_ROBOT, NO_TICK, SCHEMA_VERSION, WARN_SEPARATION,
};
use nalgebra::Vector2;
use plant::{LeaderSensing, Measurement, OwnMeasurement};

use crate::{Command, RobotMeasurement};

fn id_or_none(id: Option<u32>) -> u32 {
    id.unwrap_or(NO_ROBOT)
}

fn some_id(id: u32) -> Option<u32> {
    (id != NO_ROBOT).then_some(id)
}

impl From<&RobotMeasurement> for bus_types::RobotMeasurement {
    /// The wire form of a robot's measurement at one tick: its entry of the frame.
    fn from(m: &RobotMeasurement) -> Self {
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
}

impl RobotMeasurement {
    /// The measurement of robot `robot` that its entry `w` of a frame carries.
    pub fn from_wire(robot: u32, w: &bus_types::RobotMeasurement) -> Self {
        Self {
            robot,
            measurement: Measurement {
                own: OwnMeasurement {
                    x: w.x_m,
                    y: w.y_m,
                    theta: w.theta_rad,
                    v: w.v_mps,
                    w: w.w_radps,
                },
                sensed: (w.has_leader != 0).then_some(LeaderSensing {
                    separation: w.separation_m,
                    bearing: w.bearing_rad,
                }),
            },
            leader: some_id(w.leader),
            next_leader: some_id(w.next_leader),
            owner: (w.owner_pid != 0).then_some(w.owner_pid),
        }
    }
}

impl Command {
    /// The wire form of this answer, sent by process `pid`.
    pub fn to_wire(&self, pid: u32) -> bus_types::Command {
        let d = &self.output.diagnostics;
        let nn = d.adaptation;
        let flag = |on: bool, f: u32| if on { f } else { 0 };
        bus_types::Command {
            tick: self.tick,
            robot: self.robot,
            kind: CommandKind::Voltages as u32,
            pid,
            schema: SCHEMA_VERSION,
            u_r_v: self.output.u[0],
            u_l_v: self.output.u[1],
            e: d.e.unwrap_or_default(),
            vc: d.vc.unwrap_or_default(),
            w1_norm: nn.map_or(0.0, |a| a.w1_norm),
            w2_norm: nn.map_or(0.0, |a| a.w2_norm),
            rho_hat: nn.map_or(0.0, |a| a.rho_hat),
            heard_tick: self.heard.unwrap_or(NO_TICK),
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
}

impl From<&bus_types::Command> for Command {
    /// The answer a voltages command carries.
    fn from(w: &bus_types::Command) -> Self {
        let has = |flag: u32| w.diagnostics & flag != 0;
        Self {
            tick: w.tick,
            robot: w.robot,
            output: ControlOutput {
                u: Vector2::new(w.u_r_v, w.u_l_v),
                diagnostics: Diagnostics {
                    e: has(HAS_E).then_some(w.e),
                    vc: has(HAS_VC).then_some(w.vc),
                    adaptation: has(HAS_ADAPTATION).then_some(AdaptationDiagnostics {
                        w1_norm: w.w1_norm,
                        w2_norm: w.w2_norm,
                        rho_hat: w.rho_hat,
                    }),
                    warning: has(WARN_SEPARATION).then_some(Warning::SeparationMismatch),
                },
            },
            heard: (w.heard_tick != NO_TICK).then_some(w.heard_tick),
        }
    }
}

/// The wire form of what robot `robot` shares at tick `tick` (a function, not a `From`: both
/// types are other crates').
pub fn share_to_wire(tick: u64, robot: u32, s: &agents::Share) -> bus_types::Share {
    let r = s.reference.unwrap_or_default();
    bus_types::Share {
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

/// What a share on the wire carries.
pub fn share_from_wire(w: &bus_types::Share) -> agents::Share {
    agents::Share {
        v: w.v_mps,
        w: w.w_radps,
        theta: w.theta_rad,
        reference: (w.has_reference != 0).then_some(ReferenceSample {
            tick: w.ref_tick,
            x: w.x_r_m,
            y: w.y_r_m,
            theta: w.theta_r_rad,
            v: w.v_r_mps,
            w: w.w_r_radps,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement(sensed: bool) -> RobotMeasurement {
        RobotMeasurement {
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
            assert_eq!(RobotMeasurement::from_wire(3, &(&m).into()), m);
        }
    }

    #[test]
    fn a_command_and_a_share_survive_the_bus_bit_for_bit() {
        let c = Command {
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
        let wire = c.to_wire(42);
        assert_eq!((wire.pid, wire.schema), (42, SCHEMA_VERSION));
        assert_eq!(Command::from(&wire), c);
        let none = Command { heard: None, ..c };
        assert_eq!(Command::from(&none.to_wire(1)), none);
        let mut quiet = c;
        quiet.output.diagnostics = Diagnostics::default();
        assert_eq!(Command::from(&quiet.to_wire(1)), quiet);
        let s = agents::Share {
            v: 4.0,
            w: -0.5,
            theta: 12.0,
            reference: None,
        };
        assert_eq!(share_from_wire(&share_to_wire(7, 2, &s)), s);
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
        assert_eq!(share_from_wire(&share_to_wire(7, 2, &relayed)), relayed);
    }
}
