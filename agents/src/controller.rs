//! The one trait every control law implements: measurements in, voltages and diagnostics out,
//! state saved and restored at tick boundaries.

use nalgebra::Vector2;
use plant::{LeaderSensing, OwnMeasurement};

/// What a follower knows of its leader at tick `k`: its own sensing, and what the leader shares
/// over the wireless link (Assumptions 2-3, zero delay).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeaderObservation {
    /// Separation `l_ij` and bearing `psi_ij`, sensed by the follower.
    pub sensed: LeaderSensing,
    /// The leader's measured linear velocity `v_i`, in m/s.
    pub v: f64,
    /// The leader's measured angular velocity `w_i`, in rad/s.
    pub w: f64,
    /// The leader's measured heading `theta_i` (unwrapped), in rad.
    pub theta: f64,
}

/// Everything a controller receives at tick `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k = k h`, in s.
    pub t: f64,
    /// The robot's own pose and velocities.
    pub own: OwnMeasurement,
    /// For a follower, what it knows of its leader.
    pub leader: Option<LeaderObservation>,
    /// The formation root's reference sample its leader relayed in the share it acted on
    /// (`None` for a robot without a leader, or when that share carried none).
    pub relayed: Option<ReferenceSample>,
}

/// What a controller reports besides its voltages, for the log and the plots. A law reports
/// what it has: what it leaves `None` stays empty in the logs, never made up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// The law's own errors `e1, e2, e3` (for the paper's laws: docs/model.md §3 and 4).
    pub e: Option<[f64; 3]>,
    /// The velocity command `V_c(k) = [v_c; w_c]`, in m/s and rad/s.
    pub vc: Option<[f64; 2]>,
    /// The adaptive estimates after this tick, for an adaptive law.
    pub adaptation: Option<AdaptationDiagnostics>,
    /// A warning the law raises at this tick (it keeps its law; the run logs the warning).
    pub warning: Option<Warning>,
}

/// A condition a law reports without changing what it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Warning {
    /// A law that steers on its own pose and a relayed stream (the trail law) senses its leader
    /// farther from or nearer to it than its slot puts it, by more than the scenario's
    /// threshold: a stalled or lost leader.
    SeparationMismatch,
}

/// An adaptive law's estimates after a tick (docs/model.md §5).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdaptationDiagnostics {
    /// `|W1_hat|_2`.
    pub w1_norm: f64,
    /// `|W2_hat|_2`.
    pub w2_norm: f64,
    /// `rho_hat`.
    pub rho_hat: f64,
}

/// A controller's answer at tick `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// `u_k = [u_r; u_l]`, in V.
    pub u: Vector2<f64>,
    /// Diagnostics for the log.
    pub diagnostics: Diagnostics,
}

/// Why a controller could not act.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ControlError {
    /// A follower law was stepped without its leader's observation.
    #[error("the follower law needs its leader's observation at tick {tick}, and none was given")]
    MissingLeader {
        /// The tick.
        tick: u64,
    },
    /// A saved state of the wrong law or size.
    #[error("cannot restore a {law} controller from {got} numbers (it saves {want})")]
    BadState {
        /// The law's name.
        law: &'static str,
        /// Numbers given.
        got: usize,
        /// Numbers the law saves.
        want: usize,
    },
}

/// A robot's control law.
///
/// `step` is called once per tick, in tick order, and does docs/model.md §7 steps 2 and 3 for its
/// robot: it computes `u_k` from the observation of tick `k`, then advances its own state to
/// `k + 1`. Between two calls the state can be saved and restored exactly.
pub trait Controller: Send {
    /// The law's name, as scenarios select it.
    fn law(&self) -> &'static str;

    /// Computes `u_k` and updates the controller state.
    fn step(&mut self, obs: &Observation) -> Result<ControlOutput, ControlError>;

    /// The controller state at the current tick boundary, as flat numbers.
    fn save(&self) -> Vec<f64>;

    /// Restores a state written by [`save`](Controller::save) of the same law and settings.
    fn restore(&mut self, state: &[f64]) -> Result<(), ControlError>;

    /// For a law that owns the formation's reference (the root of the tree), the sample of the
    /// reference at tick `tick` (the next tick to be stepped), which the robot shares with its
    /// followers before it steps; `None` (the default) for every other law.
    fn reference_sample(&self, tick: u64) -> Option<ReferenceSample> {
        let _ = tick;
        None
    }
}

/// A sample of the formation root's virtual reference robot (docs/model.md §2) at tick `tick`:
/// what the root puts in its share and every follower relays down the tree (issue 16).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSample {
    /// The tick `k` of the sample.
    pub tick: u64,
    /// `x_r(t_k)`, in m.
    pub x: f64,
    /// `y_r(t_k)`, in m.
    pub y: f64,
    /// `theta_r(t_k)` (unwrapped), in rad.
    pub theta: f64,
    /// `v_r(t_k)`, in m/s.
    pub v: f64,
    /// `w_r(t_k)`, in rad/s.
    pub w: f64,
}

/// What a robot shares with its followers over the wireless link at tick `k` (Assumptions 2-3):
/// its own measured `v, w, theta`, and the newest sample of the root's reference it has (its
/// own, for the root; the one it heard last, for a follower: one hop per tick).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Share {
    /// Measured linear velocity, in m/s.
    pub v: f64,
    /// Measured angular velocity, in rad/s.
    pub w: f64,
    /// Measured heading (unwrapped), in rad.
    pub theta: f64,
    /// The root's reference sample relayed, if the robot has one.
    pub reference: Option<ReferenceSample>,
}

impl Share {
    /// What a robot with this measurement shares, relaying `reference`.
    pub fn of(own: &OwnMeasurement, reference: Option<ReferenceSample>) -> Self {
        Self {
            v: own.v,
            w: own.w,
            theta: own.theta,
            reference,
        }
    }
}

impl Observation {
    /// The observation of tick `tick` from the plant's measurement and, for a follower, what its
    /// leader shared. A follower whose sensing or share is missing gets no leader observation.
    pub fn new(tick: u64, t: f64, measurement: &plant::Measurement, share: Option<Share>) -> Self {
        let leader = match (measurement.sensed, share) {
            (Some(sensed), Some(s)) => Some(LeaderObservation {
                sensed,
                v: s.v,
                w: s.w,
                theta: s.theta,
            }),
            _ => None,
        };
        Self {
            tick,
            t,
            own: measurement.own,
            leader,
            relayed: share.and_then(|s| s.reference),
        }
    }
}
