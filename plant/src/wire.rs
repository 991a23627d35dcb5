//! A measurement to and from its slot in the bus frame (`bus_types::RobotMeasurement`): the one
//! conversion the plant process, the agents and the socket baseline share.

use bus_types::RobotMeasurement;

use crate::sensors::{OwnMeasurement, Sensed};
use crate::world::Measurement;

/// The bus slot of `m`; `leader` is the sensed leader and `next_leader` the one of the next tick
/// ([`bus_types::NO_ROBOT`] for none).
pub fn slot_of(m: &Measurement, leader: u32, next_leader: u32) -> RobotMeasurement {
    let (has_leader, separation_m, bearing_rad) = match m.sensed {
        Some(s) => (1, s.separation, s.bearing),
        None => (0, 0.0, 0.0),
    };
    RobotMeasurement {
        active: 1,
        has_leader,
        leader,
        next_leader,
        x_m: m.own.x,
        y_m: m.own.y,
        theta_rad: m.own.theta,
        v_mps: m.own.v,
        w_radps: m.own.w,
        separation_m,
        bearing_rad,
    }
}

/// The measurement a bus slot carries.
pub fn measurement_of(slot: &RobotMeasurement) -> Measurement {
    Measurement {
        own: OwnMeasurement {
            x: slot.x_m,
            y: slot.y_m,
            theta: slot.theta_rad,
            v: slot.v_mps,
            w: slot.w_radps,
        },
        sensed: (slot.has_leader != 0).then_some(Sensed {
            separation: slot.separation_m,
            bearing: slot.bearing_rad,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus_types::NO_ROBOT;

    #[test]
    fn a_measurement_survives_the_bus_bit_for_bit() {
        let m = Measurement {
            own: OwnMeasurement {
                x: 0.1,
                y: -2.0,
                theta: 1.0 / 3.0,
                v: 5.0,
                w: -0.0,
            },
            sensed: Some(Sensed {
                separation: 2.0,
                bearing: -2.1,
            }),
        };
        assert_eq!(measurement_of(&slot_of(&m, 0, 0)), m);
        let leader = Measurement { sensed: None, ..m };
        let slot = slot_of(&leader, NO_ROBOT, NO_ROBOT);
        assert_eq!(measurement_of(&slot), leader);
    }
}
