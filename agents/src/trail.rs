//! The trail follower law (issue 16): a follower keeps its place along the formation root's
//! reference path instead of at a fixed bearing in its leader's frame.
//!
//! The slot of robot `j` is the root's reference delayed by the arc length `S_j` behind it and
//! shifted `Y_j` to its left ([`TrailOffset`], composed link by link from each link's separation
//! and bearing in the straight-line formation). The robot tracks that slot with the paper's
//! leader law, eqs. (28)-(29) with the leader's gains (docs/model.md §3), and the paper's voltage
//! law and adaptation (docs/model.md §5) as the inner loop. It steers on its own pose and the
//! relayed reference samples only: what it senses of its leader feeds a warning, never the law.
//!
//! Because every follower tracks the same path, an error does not pass from link to link: the
//! heading response of robot `j` to its leader's is not in the loop at all. The price is that a
//! follower keeps its lane along the path, so in a turn its bearing to its leader differs from
//! the paper's fixed `psi_d` by design (a few degrees in the paper's turns).
//!
//! Before it has heard any sample the robot holds its pose (slot = its own pose at rest).

use nalgebra::Vector2;

use crate::adaptation::AdaptiveVoltage;
use crate::controller::{
    AdaptationDiagnostics, ControlError, ControlOutput, Controller, Diagnostics, Observation,
    Warning,
};
use crate::leader::{LeaderGains, LeaderLaw};
use crate::path::{PathHistory, SlotPoint, TrailOffset};

/// The sum of a chain's increments: the offset along the root's path.
fn summed(chain: &[TrailOffset]) -> TrailOffset {
    chain
        .iter()
        .fold(TrailOffset::default(), |o, l| TrailOffset {
            behind: o.behind + l.behind,
            lateral: o.lateral + l.lateral,
        })
}
use crate::reference::ReferencePose;

/// The least lane speed the lateral gain is scheduled on, as a fraction of `v_r`: a lane near
/// the centre of a turn barely moves, and the heading cannot correct `e2` faster than the
/// robot moves.
pub const MIN_LANE_SPEED: f64 = 0.1;

/// Along which path a trail follower measures each link's spacing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Spacing {
    /// Along the root's reference path: the slot is `S` of the root's arc behind it, `S` and `Y`
    /// summed over the links (the default, for trees too).
    #[default]
    Root,
    /// Along each leader's own lane (the variant): each link's `S` is lane arc length behind
    /// its leader's slot ([`PathHistory::slot_along_lanes`]).
    Leader,
}

/// Where a trail follower's slot is and when it warns.
#[derive(Clone, Debug, PartialEq)]
pub struct TrailSlot {
    /// Each link's `S` and `Y` increments from the root down to this robot, in the
    /// straight-line formation ([`TrailOffset::then`] from zero, link by link).
    pub chain: Vec<TrailOffset>,
    /// How the spacing is measured.
    pub spacing: Spacing,
    /// Warn when the sensed separation `l_ij` differs from the slots' by more than this, in m
    /// (`None`: never).
    pub warn_separation: Option<f64>,
}

/// The trail law of one follower.
#[derive(Clone, Debug)]
pub struct TrailLaw {
    gains: LeaderGains,
    slot: TrailSlot,
    d: f64,
    history: PathHistory,
    voltage: AdaptiveVoltage,
}

impl TrailLaw {
    /// A follower at tick 0 that has heard nothing; `d` is the front-point offset (m), `h` the
    /// step (s).
    pub fn new(
        gains: LeaderGains,
        slot: TrailSlot,
        d: f64,
        h: f64,
        voltage: AdaptiveVoltage,
    ) -> Self {
        Self {
            gains,
            slot,
            d,
            history: PathHistory::new(h),
            voltage,
        }
    }

    /// The slot at tick `tick` of the robot at the end of `chain`, if a sample was heard.
    fn slot_of(&self, tick: u64, chain: &[TrailOffset]) -> Option<SlotPoint> {
        match self.slot.spacing {
            Spacing::Root => self.history.slot(tick, summed(chain)),
            Spacing::Leader => self.history.slot_along_lanes(tick, chain),
        }
    }

    /// The robot's slot at tick `tick`, if it has heard a sample.
    pub fn slot_at(&self, tick: u64) -> Option<SlotPoint> {
        self.slot_of(tick, &self.slot.chain)
    }

    /// Its leader's slot at tick `tick` (the root's: the reference itself).
    fn leader_slot_at(&self, tick: u64) -> Option<SlotPoint> {
        let n = self.slot.chain.len().saturating_sub(1);
        self.slot_of(tick, &self.slot.chain[..n])
    }

    /// The separation `l_ij = |p_j - c_i|` the two slots imply at tick `tick` (robot on its
    /// slot, leader on its own).
    pub fn slot_separation(&self, tick: u64) -> Option<f64> {
        let own = self.slot_at(tick)?.pose;
        let leader = self.leader_slot_at(tick)?.pose;
        let (sin, cos) = own.theta.sin_cos();
        Some((own.x + self.d * cos - leader.x).hypot(own.y + self.d * sin - leader.y))
    }

    /// The number of relayed samples kept (the history its slot still needs).
    pub fn kept(&self) -> usize {
        self.history.len()
    }
}

impl Controller for TrailLaw {
    fn law(&self) -> &'static str {
        "trail"
    }

    fn step(&mut self, obs: &Observation) -> Result<ControlOutput, ControlError> {
        if let Some(sample) = obs.relayed {
            self.history.push(sample);
        }
        let own = &obs.own;
        let slot = self.slot_at(obs.tick);
        let target = slot.unwrap_or(SlotPoint {
            pose: ReferencePose {
                x: own.x,
                y: own.y,
                theta: own.theta,
            },
            v: 0.0,
            w: 0.0,
            v_path: 0.0,
            arc: 0.0,
        });
        let g = &self.gains;
        let (v_s, w_s, v_r) = (target.v, target.w, target.v_path);
        // The slot's errors (as the leader's, docs/model.md §3) and V_c, eq. (28), with the slot
        // as the reference, its feedback scheduled so that every lane has the root's lateral loop: the gain from e2
        // to the heading rate to e2 again is k2 v e2 times the lane speed v_s, so the lane
        // uses k2 v_r^2 / v_s on e2 and k3 v_r on sin(e3). On the column (lane 0, v_s = v_r)
        // this is eq. (28) exactly. With eq. (28)'s k2 v_s, k3 v_s the outer lanes of a tree
        // (v_s up to 1.9 v_r in the paper's turns) went into a limit cycle of +-25 rad/s after
        // the load change (measured, docs/string-stability.md).
        let v_lane = v_s.abs().max(MIN_LANE_SPEED * v_r.abs());
        let k2_v = if v_lane > 0.0 {
            g.k2 * v_r * v_r / v_lane
        } else {
            0.0
        };
        let e = LeaderLaw::errors(&target.pose, own.x, own.y, own.theta);
        let vc = Vector2::new(
            v_s * e[2].cos() + g.k1 * e[0],
            w_s + k2_v * e[1] + g.k3 * v_r * e[2].sin(),
        );
        let ec = vc - Vector2::new(own.v, own.w);
        let varpi = Vector2::new(e[0], e[2].sin() / g.k2);
        let (u, nn) = self.voltage.voltages(vc, ec, varpi);

        let warning = match (self.slot.warn_separation, obs.leader) {
            (Some(limit), Some(leader)) => self
                .slot_separation(obs.tick)
                .filter(|want| (leader.sensed.separation - want).abs() > limit)
                .map(|_| Warning::SeparationMismatch),
            _ => None,
        };

        // Step 3: forget what neither this slot nor the leader's needs any more (the leader's
        // slot is ahead of this one on the path).
        if let Some(s) = slot {
            self.history.forget_before(s.arc);
        }
        Ok(ControlOutput {
            u,
            diagnostics: Diagnostics {
                e: Some(e),
                vc: Some([vc[0], vc[1]]),
                adaptation: Some(AdaptationDiagnostics {
                    w1_norm: nn.w1_norm,
                    w2_norm: nn.w2_norm,
                    rho_hat: nn.rho_hat,
                }),
                warning,
            },
        })
    }

    /// The kept samples ([`PathHistory::save`]), then the adaptive state.
    fn save(&self) -> Vec<f64> {
        let mut out = vec![];
        self.history.save(&mut out);
        self.voltage.save(&mut out);
        out
    }

    fn restore(&mut self, state: &[f64]) -> Result<(), ControlError> {
        let bad = |want| ControlError::BadState {
            law: "trail",
            got: state.len(),
            want,
        };
        let mut history = self.history.clone();
        let used = history
            .restore(state)
            .ok_or_else(|| bad(1 + self.voltage.saved_len()))?;
        let want = used + self.voltage.saved_len();
        if state.len() != want {
            return Err(bad(want));
        }
        self.history = history;
        self.voltage.restore(&state[used..]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{LeaderObservation, ReferenceSample};
    use crate::rbf::{RbfLayer, RbfSettings};
    use plant::{ActuatorModel, BodyParams, LeaderSensing, OwnMeasurement};

    const H: f64 = 0.001;

    fn law(offset: TrailOffset) -> TrailLaw {
        let gains = LeaderGains::default();
        let voltage = AdaptiveVoltage::new(
            RbfLayer::new(&RbfSettings::default()),
            gains.rates(),
            ActuatorModel::new(&BodyParams::default()),
            H,
            true,
            None,
        );
        TrailLaw::new(
            gains,
            TrailSlot {
                chain: vec![offset],
                spacing: Spacing::Root,
                warn_separation: Some(0.5),
            },
            0.25,
            H,
            voltage,
        )
    }

    /// The straight reference `x_r = 5 t` along the x axis at tick `k`.
    fn sample(k: u64) -> ReferenceSample {
        ReferenceSample {
            tick: k,
            x: 5.0 * k as f64 * H,
            y: 0.0,
            theta: 0.0,
            v: 5.0,
            w: 0.0,
        }
    }

    fn obs(k: u64, x: f64, relayed: Option<ReferenceSample>, sensed: Option<f64>) -> Observation {
        Observation {
            tick: k,
            t: k as f64 * H,
            own: OwnMeasurement {
                x,
                y: 0.0,
                theta: 0.0,
                v: 5.0,
                w: 0.0,
            },
            leader: sensed.map(|separation| LeaderObservation {
                sensed: LeaderSensing {
                    separation,
                    bearing: std::f64::consts::PI,
                },
                v: 5.0,
                w: 0.0,
                theta: 0.0,
            }),
            relayed,
        }
    }

    const COLUMN: TrailOffset = TrailOffset {
        behind: 2.25,
        lateral: 0.0,
    };

    #[test]
    fn before_any_sample_the_robot_holds_its_pose() {
        let mut l = law(COLUMN);
        let out = l.step(&obs(0, -2.25, None, Some(2.0))).unwrap();
        assert_eq!(out.diagnostics.e, Some([0.0, 0.0, 0.0]));
        assert_eq!(out.diagnostics.vc, Some([0.0, 0.0]));
        assert_eq!(out.diagnostics.warning, None, "no slot, nothing to compare");
    }

    /// On its slot (2.25 m of arc behind the root's point, its front point 2 m from the root's
    /// slot), the robot has no error, is commanded the root's speed and does not warn; its
    /// leader sensed 1 m farther off makes it warn, and nothing else changes.
    #[test]
    fn on_its_slot_the_errors_are_zero_and_a_distant_leader_is_a_warning() {
        let mut l = law(COLUMN);
        let mut far = law(COLUMN);
        for k in 0..100 {
            let x = 5.0 * k as f64 * H - 2.25;
            let a = l.step(&obs(k, x, Some(sample(k)), Some(2.0))).unwrap();
            let b = far.step(&obs(k, x, Some(sample(k)), Some(3.0))).unwrap();
            let e = a.diagnostics.e.unwrap();
            assert!(e.iter().all(|e| e.abs() < 1e-12), "tick {k}: {e:?}");
            let vc = a.diagnostics.vc.unwrap();
            assert!((vc[0] - 5.0).abs() < 1e-9 && vc[1].abs() < 1e-12, "{vc:?}");
            assert!((l.slot_separation(k).unwrap() - 2.0).abs() < 1e-12);
            assert_eq!(a.diagnostics.warning, None);
            assert_eq!(b.diagnostics.warning, Some(Warning::SeparationMismatch));
            assert_eq!(a.u, b.u, "the warning does not change the law");
        }
        // The history holds what the slot needs: 2.25 m of arc is 450 ticks; 100 heard.
        assert_eq!(l.kept(), 100);
    }

    /// A sample heard late, or not at all, moves the slot by nothing on a steady reference: the
    /// root's arc length is extrapolated from the newest sample's tick.
    #[test]
    fn a_late_sample_is_extrapolated_to_the_current_tick() {
        let mut fresh = law(COLUMN);
        let mut late = law(COLUMN);
        for k in 0..600u64 {
            fresh.step(&obs(k, 0.0, Some(sample(k)), None)).unwrap();
            let heard = k.checked_sub(20).map(sample);
            late.step(&obs(k, 0.0, heard, None)).unwrap();
            if k >= 20 {
                let (a, b) = (fresh.slot_at(k).unwrap(), late.slot_at(k).unwrap());
                assert!((a.pose.x - b.pose.x).abs() < 1e-9, "tick {k}");
            }
        }
        // The history is forgotten behind the slot: about 450 samples kept, not 600.
        assert!(fresh.kept() <= 452, "{}", fresh.kept());
    }

    #[test]
    fn a_saved_law_continues_bit_for_bit() {
        let mut a = law(COLUMN);
        for k in 0..500 {
            a.step(&obs(k, -2.0, Some(sample(k)), Some(2.1))).unwrap();
        }
        let saved = a.save();
        let mut b = law(COLUMN);
        b.restore(&saved).unwrap();
        for k in 500..600 {
            let o = obs(k, -2.0 + 0.001 * k as f64, Some(sample(k)), Some(2.1));
            let (x, y) = (a.step(&o).unwrap(), b.step(&o).unwrap());
            assert_eq!(x.u[0].to_bits(), y.u[0].to_bits());
            assert_eq!(x.u[1].to_bits(), y.u[1].to_bits());
            assert_eq!(x.diagnostics, y.diagnostics);
        }
        assert!(b.restore(&saved[..saved.len() - 1]).is_err());
        assert!(b.restore(&[]).is_err());
    }
}
