//! What can be wrong with a scenario: its content ([`ScenarioError`]), with the file it is in
//! ([`ScenarioFileError`]), or a robot's start ([`StartError`]).

use std::fmt;

/// A problem with a scenario's content.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid TOML, a missing or unknown field, or a value of the wrong type.
    #[error("{0}")]
    Syntax(String),
    /// No robot at all.
    #[error("robots: the scenario has no robot")]
    NoRobots,
    /// Two robots with one id.
    #[error("robots: robot id {id} appears more than once")]
    DuplicateId {
        /// The id.
        id: u32,
    },
    /// An id above [`MAX_ROBOT_ID`](crate::model::MAX_ROBOT_ID).
    #[error("robot {id}: id is above the largest allowed, {max}")]
    IdTooLarge {
        /// The id.
        id: u32,
        /// The limit.
        max: u32,
    },
    /// A leader id that is no robot.
    #[error("robot {robot}: leader {leader} is not a robot (robots: {known})")]
    UnknownLeader {
        /// The follower.
        robot: u32,
        /// Its leader id.
        leader: u32,
        /// The ids there are.
        known: IdList,
    },
    /// A robot whose leader is itself.
    #[error("robot {robot}: a robot cannot follow itself (leader = {robot})")]
    FollowsItself {
        /// The robot.
        robot: u32,
    },
    /// A cycle in the leader graph.
    #[error("robots: the leader graph has a cycle: {0}")]
    LeaderCycle(Cycle),
    /// Every robot has a leader.
    #[error("robots: every robot has a leader, so none tracks the reference (leave `leader` out of one)")]
    NoLeaderlessRobot,
    /// A follower without `separation` or `bearing_deg`.
    #[error("robot {robot}: a follower needs `{field}`")]
    MissingFollowerField {
        /// The follower.
        robot: u32,
        /// The missing key.
        field: &'static str,
    },
    /// `separation` or `bearing_deg` on a robot without a leader.
    #[error("robot {robot}: `{field}` is set but the robot has no `leader`")]
    FieldWithoutLeader {
        /// The robot.
        robot: u32,
        /// The key.
        field: &'static str,
    },
    /// A law that is not built in, or bad parameters of a law; or an empty agent command.
    #[error("robot {robot}: {problem}")]
    Controller {
        /// The robot.
        robot: u32,
        /// What is wrong, naming the law and the key.
        problem: String,
    },
    /// A named group (`[[groups]]`, `index` from 0 in file order) that cannot run.
    #[error("groups[{index}] ({robots}): {problem}")]
    Group {
        /// Its place among the `[[groups]]` of the file, from 0.
        index: usize,
        /// Its robots, as written: `robots 1, 2`, the first 8 of a longer list and its length.
        robots: String,
        /// What is wrong, naming the robot.
        problem: String,
    },
    /// A number that is NaN or infinite.
    #[error("{field}: must be a finite number (got {})", shown(*.value))]
    NonFinite {
        /// Dotted key.
        field: String,
        /// The value.
        value: f64,
    },
    /// A number out of its range.
    #[error("{field}: must be {rule} (got {})", shown(*.value))]
    OutOfRange {
        /// Dotted key.
        field: String,
        /// The rule, e.g. "> 0".
        rule: &'static str,
        /// The value.
        value: f64,
    },
    /// Body constants whose actuator model is singular or not finite.
    #[error("plant.body: {constants} give a singular or non-finite actuator model (B, its inverse, a1, a2)")]
    DegenerateBody {
        /// The constants that enter the model, with their values.
        constants: String,
    },
    /// `h` does not divide `T`.
    #[error("step: {step} s does not divide duration {duration} s into whole ticks")]
    StepDoesNotDivide {
        /// `h`.
        step: f64,
        /// `T`.
        duration: f64,
    },
    /// A robot's pose or slot that the plant cannot simulate (see [`crate::check_start`]).
    #[error("robot {robot}: {problem}")]
    BadStart {
        /// The robot.
        robot: u32,
        /// What is wrong, and with which key.
        problem: StartError,
    },
    /// A scenario text beyond [`crate::limits::MAX_SCENARIO_BYTES`], refused unread.
    #[error("the scenario is {bytes} bytes, more than the {max} bytes ({} MiB) a scenario may have", *.max >> 20)]
    TooLarge {
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// More robots than a scenario (or a co-simulation) holds.
    #[error("robots: {count} robots, more than the {max} (ids 0 to {}) {holder}", *.max - 1)]
    TooManyRobots {
        /// How many.
        count: usize,
        /// The limit.
        max: usize,
        /// Who holds at most `max`: `a scenario may hold`.
        holder: &'static str,
    },
    /// A string beyond its limit ([`crate::limits`]).
    #[error("{field}: {bytes} bytes long, more than the {max} bytes allowed")]
    TooLong {
        /// Dotted key.
        field: String,
        /// Its length.
        bytes: usize,
        /// The limit.
        max: usize,
    },
    /// A malformed piecewise schedule.
    #[error("reference.{field}: {problem}")]
    BadSchedule {
        /// The schedule's key.
        field: &'static str,
        /// What is wrong.
        problem: String,
    },
}

/// A list of robot ids, shown as `0, 1, 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct IdList(pub Vec<u32>);

impl fmt::Display for IdList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ids: Vec<String> = self.0.iter().map(u32::to_string).collect();
        f.write_str(&ids.join(", "))
    }
}

impl IdList {
    /// `robots 1, 2, 3` for a message, at most `most` ids of it and then `... (N in all)`;
    /// `no robots` when empty.
    pub fn shown_at_most(&self, most: usize) -> String {
        match self.0.len() > most {
            false if self.0.is_empty() => "no robots".into(),
            false => format!("robots {self}"),
            true => format!(
                "robots {}, ... ({} in all)",
                IdList(self.0[..most].to_vec()),
                self.0.len()
            ),
        }
    }
}

/// A leader cycle, shown as `1 -> 2 -> 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle(pub Vec<u32>);

impl fmt::Display for Cycle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ids: Vec<String> = self.0.iter().map(u32::to_string).collect();
        f.write_str(&ids.join(" -> "))
    }
}

/// A scenario problem, with the file (or built-in name) it is in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {problem}")]
pub struct ScenarioFileError {
    /// The file path or `built-in scenario NAME`.
    pub origin: String,
    /// The problem.
    pub problem: ScenarioError,
}

/// A number for a message: as written for everyday magnitudes, in exponent form beyond (a
/// separation of `1e300`, not three hundred digits).
pub fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-6..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A robot's pose or slot that the plant cannot simulate, named by its scenario key (angles in
/// degrees, as the file and the flags give them).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct StartError {
    /// The key: `pose`, `pose.x`, `pose.theta_deg`, `separation`, `bearing_deg`.
    pub field: &'static str,
    /// The rule broken, with the value found.
    pub problem: String,
}
