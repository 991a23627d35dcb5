//! The virtual reference robot of docs/model.md §2, owned by a leader's controller.

use serde::{Deserialize, Serialize};

/// One piece of a piecewise-constant signal: `value` while `t < until` (or `t <= until` when
/// `inclusive`), up to the next piece.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Piece {
    /// The value on this piece (unit of the signal).
    pub value: f64,
    /// End of this piece, in s; the last piece has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
    /// Whether `t = until` still belongs to this piece. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub inclusive: bool,
}

/// A piecewise-constant signal of time: the first piece whose end `t` has not passed.
pub type Schedule = Vec<Piece>;

/// The value of `schedule` at `t`, with the inequalities as the pieces state them.
pub fn value_at(schedule: &[Piece], t: f64) -> f64 {
    for p in schedule {
        match p.until {
            None => return p.value,
            Some(end) if t < end || (p.inclusive && t == end) => return p.value,
            Some(_) => {}
        }
    }
    // Validation makes the last piece open-ended; keep the last value otherwise.
    schedule.last().map_or(0.0, |p| p.value)
}

/// How the reference moves (docs/model.md §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// `theta_r` integrates the turn rate `w_r`, the position follows the exact arc
    /// (the s-curve).
    TurnRate {
        /// `v_r(t)`, in m/s.
        speed: Schedule,
        /// `w_r(t)`, in rad/s.
        turn_rate: Schedule,
    },
    /// `theta_r(t)` is given directly, `w_r = 0`, and the position advances by
    /// `h v_r(t_k) (cos theta_r(t_k), sin theta_r(t_k))` (the right angle).
    Heading {
        /// `v_r(t)`, in m/s.
        speed: Schedule,
        /// `theta_r(t)`, in **degrees**.
        heading_deg: Schedule,
    },
}

/// Pose of the virtual reference robot `q_r = (x_r, y_r, theta_r)`, in m and rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferencePose {
    /// `x_r`, in m.
    pub x: f64,
    /// `y_r`, in m.
    pub y: f64,
    /// `theta_r`, in rad.
    pub theta: f64,
}

impl ReferenceSpec {
    /// Every schedule of the reference, with its field name.
    pub fn schedules(&self) -> [(&'static str, &Schedule); 2] {
        match self {
            Self::TurnRate { speed, turn_rate } => [("speed", speed), ("turn_rate", turn_rate)],
            Self::Heading { speed, heading_deg } => {
                [("speed", speed), ("heading_deg", heading_deg)]
            }
        }
    }

    /// `(v_r(t), w_r(t))`, in m/s and rad/s.
    pub fn velocity(&self, t: f64) -> (f64, f64) {
        match self {
            Self::TurnRate { speed, turn_rate } => (value_at(speed, t), value_at(turn_rate, t)),
            Self::Heading { speed, .. } => (value_at(speed, t), 0.0),
        }
    }

    /// The reference pose at `t = 0`: the origin, heading 0 (or the schedule's heading at 0).
    pub fn start(&self) -> ReferencePose {
        let theta = match self {
            Self::TurnRate { .. } => 0.0,
            Self::Heading { heading_deg, .. } => value_at(heading_deg, 0.0).to_radians(),
        };
        ReferencePose {
            x: 0.0,
            y: 0.0,
            theta,
        }
    }

    /// Advances the pose at `t_k` by one step `h` to `t_next = t_{k+1}`, with `v_r(t_k)` and
    /// `w_r(t_k)` held (docs/model.md §2).
    pub fn advance(&self, q: ReferencePose, t_k: f64, t_next: f64, h: f64) -> ReferencePose {
        let (v, w) = self.velocity(t_k);
        match self {
            Self::TurnRate { .. } => {
                let theta = q.theta + w * h;
                if w == 0.0 {
                    ReferencePose {
                        x: q.x + v * h * q.theta.cos(),
                        y: q.y + v * h * q.theta.sin(),
                        theta,
                    }
                } else {
                    // Exact arc of radius v / w.
                    ReferencePose {
                        x: q.x + v / w * (theta.sin() - q.theta.sin()),
                        y: q.y - v / w * (theta.cos() - q.theta.cos()),
                        theta,
                    }
                }
            }
            Self::Heading { heading_deg, .. } => ReferencePose {
                x: q.x + h * v * q.theta.cos(),
                y: q.y + h * v * q.theta.sin(),
                theta: value_at(heading_deg, t_next).to_radians(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(value: f64, until: Option<f64>, inclusive: bool) -> Piece {
        Piece {
            value,
            until,
            inclusive,
        }
    }

    #[test]
    fn inequalities_are_as_written() {
        let s = vec![piece(0.5, Some(10.0), true), piece(-0.5, None, false)];
        assert_eq!(value_at(&s, 10.0), 0.5);
        assert_eq!(value_at(&s, 10.001), -0.5);
        let r = vec![piece(5.0, Some(8.0), false), piece(2.0, None, false)];
        assert_eq!(value_at(&r, 7.999), 5.0);
        assert_eq!(value_at(&r, 8.0), 2.0);
    }

    #[test]
    fn arc_stays_on_the_circle() {
        let spec = ReferenceSpec::TurnRate {
            speed: vec![piece(5.0, None, false)],
            turn_rate: vec![piece(0.5, None, false)],
        };
        let h = 0.001;
        let mut q = spec.start();
        for k in 0..5000u64 {
            q = spec.advance(q, k as f64 * h, (k + 1) as f64 * h, h);
        }
        // Circle of radius 10 centred at (0, 10).
        let r = (q.x * q.x + (q.y - 10.0) * (q.y - 10.0)).sqrt();
        assert!((r - 10.0).abs() < 1e-9, "radius {r}");
        assert!((q.theta - 2.5).abs() < 1e-12);
    }
}
