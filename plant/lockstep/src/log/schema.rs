//! The row schema of the run's CSV logs: each file's header line and its row type, and how
//! one row is formatted ([`CsvRow::write_csv`]). The writers ([`super::CsvLog`],
//! [`super::RunLog`]) buffer and write these rows; the reader ([`super::parse_trajectory`] and
//! the others) checks each file's header against these and reads the rows back.

use std::io::Write;

use plant::BodyState;
use plant::FormationError;

/// The header line of `trajectory.csv` (docs/model.md §8), without the newline.
pub const TRAJECTORY_HEADER: &str =
    "tick,t,robot,x,y,theta,v,omega,u_r,u_l,sep_err,bearing_err,e1,e2,e3";

/// One row of `trajectory.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k = k h`, in s.
    pub t: f64,
    /// Robot id.
    pub robot: u32,
    /// Body state at `t_k` (axle midpoint, `theta` unwrapped).
    pub state: BodyState,
    /// `u_k = [u_r; u_l]`, in V.
    pub u: [f64; 2],
    /// Formation error for a follower; empty cells for a robot without a leader.
    pub formation: Option<FormationError>,
    /// The robot's own controller errors `e1, e2, e3` (docs/model.md §3 and 4); empty cells
    /// for a law that reports none.
    pub e: Option<[f64; 3]>,
}

impl TrajectoryRow {
    /// Appends the row and its newline to `out`, every number in shortest round-trip form
    /// (Rust's `Display` for `f64`: the fewest digits that read back to the same bits).
    pub fn write_csv(&self, out: &mut Vec<u8>) {
        let s = &self.state;
        // Writing into a Vec cannot fail.
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{},{},",
            self.tick, self.t, self.robot, s.x, s.y, s.theta, s.v, s.w, self.u[0], self.u[1]
        );
        let _ = match self.formation {
            Some(f) => write!(out, "{},{},", f.separation, f.bearing),
            None => write!(out, ",,"),
        };
        let _ = match self.e {
            Some(e) => writeln!(out, "{},{},{}", e[0], e[1], e[2]),
            None => writeln!(out, ",,"),
        };
    }
}

/// A row of one of the run's CSV files.
pub trait CsvRow {
    /// Appends the row and its newline to `out`.
    fn write_csv(&self, out: &mut Vec<u8>);
    /// The tick the row belongs to.
    fn tick(&self) -> u64;
}

impl CsvRow for TrajectoryRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        TrajectoryRow::write_csv(self, out)
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `adaptation.csv`, without the newline.
pub const ADAPTATION_HEADER: &str = "tick,t,robot,w1_norm,w2_norm,rho_hat";

/// One row of `adaptation.csv`: a robot's adaptive estimates after tick `k` (docs/model.md §5),
/// for the plots (not one of the paper's logs, docs/model.md section 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptationRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// Robot id.
    pub robot: u32,
    /// `|W1_hat|_2`; empty for a law without adaptation.
    pub w1_norm: Option<f64>,
    /// `|W2_hat|_2`; empty for a law without adaptation.
    pub w2_norm: Option<f64>,
    /// `rho_hat`; empty for a law without adaptation.
    pub rho_hat: Option<f64>,
}

/// A number, or an empty cell.
struct Cell(Option<f64>);

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(v) => write!(f, "{v}"),
            None => Ok(()),
        }
    }
}

impl CsvRow for AdaptationRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{}",
            self.tick,
            self.t,
            self.robot,
            Cell(self.w1_norm),
            Cell(self.w2_norm),
            Cell(self.rho_hat)
        );
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `link.csv`, without the newline.
pub const LINK_HEADER: &str = "tick,t,robot,leader,sent_tick,age_ticks";

/// One row of `link.csv`, written when the leader-follower link is delayed or lossy: which of
/// its leader's shares a follower acted on at tick `k` (not one of the paper's logs, docs/model.md section 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// The follower.
    pub robot: u32,
    /// Its leader at tick `k`.
    pub leader: u32,
    /// The tick the share it used was sent at; `None` (empty cells) when it had heard none.
    pub sent: Option<u64>,
}

impl CsvRow for LinkRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = match self.sent {
            Some(s) => writeln!(
                out,
                "{},{},{},{},{},{}",
                self.tick,
                self.t,
                self.robot,
                self.leader,
                s,
                self.tick.saturating_sub(s)
            ),
            None => writeln!(
                out,
                "{},{},{},{},,",
                self.tick, self.t, self.robot, self.leader
            ),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `warnings.csv`, without the newline.
pub const WARNINGS_HEADER: &str = "tick,t,robot,leader,warning,separation_m";

/// What an [`WarningRow`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WarningKind {
    /// From this tick on the robot's law warns that the separation it senses differs from its
    /// slot's by more than the scenario's threshold (the trail law: a stalled or lost leader).
    SeparationMismatch,
    /// From this tick on it no longer warns.
    SeparationMismatchEnd,
}

impl WarningKind {
    /// Its name in `warnings.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::SeparationMismatch => "separation-mismatch",
            Self::SeparationMismatchEnd => "separation-mismatch-end",
        }
    }
}

/// One row of `warnings.csv`: a warning of a robot's law beginning or ending at tick `k` (not
/// one of the paper's logs, docs/model.md §8; one row per change, not per tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarningRow {
    /// Tick `k`.
    pub tick: u64,
    /// `t_k`, in s.
    pub t: f64,
    /// The robot.
    pub robot: u32,
    /// Its leader at tick `k`, if it senses one.
    pub leader: Option<u32>,
    /// What happened.
    pub event: WarningKind,
    /// The separation `l_ij` it senses at tick `k`, in m; empty without a leader.
    pub separation: Option<f64>,
}

impl CsvRow for WarningRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = write!(out, "{},{},{},", self.tick, self.t, self.robot);
        let _ = match self.leader {
            Some(l) => write!(out, "{l},"),
            None => write!(out, ","),
        };
        let _ = match self.separation {
            Some(l) => writeln!(out, "{},{l}", self.event.name()),
            None => writeln!(out, "{},", self.event.name()),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

/// The header line of `membership.csv`, without the newline.
pub const MEMBERSHIP_HEADER: &str = "tick,robot,event,leader,separation,bearing";

/// What happened to a robot at a tick boundary, in `membership.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MembershipEvent {
    /// The robot is in the run from this tick on, with the row's slot.
    Joined,
    /// The robot left; its last row is at the tick before.
    Left,
    /// The robot follows the row's leader, with the row's slot, from this tick on.
    Relinked,
}

impl std::fmt::Display for MembershipEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MembershipEvent::Joined => "joined",
            MembershipEvent::Left => "left",
            MembershipEvent::Relinked => "relinked",
        })
    }
}

/// One row of `membership.csv`: a join, a removal or a reassignment at a tick boundary, so
/// that a run's readers (replay, `plot`, `report`) know who follows whom after `scenario.toml`
/// (written at the start) stops telling. The robots of the scenario have no rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MembershipRow {
    /// The tick boundary: the first tick of the change.
    pub tick: u64,
    /// The robot.
    pub robot: u32,
    /// What happened.
    pub event: MembershipEvent,
    /// The robot's leader, desired separation `l_d` (m) and bearing `psi_d` (rad) from this
    /// tick on; `None` (empty cells) for [`MembershipEvent::Left`].
    pub slot: Option<plant::Slot>,
}

impl CsvRow for MembershipRow {
    fn write_csv(&self, out: &mut Vec<u8>) {
        let _ = match self.slot {
            Some(s) => writeln!(
                out,
                "{},{},{},{},{},{}",
                self.tick, self.robot, self.event, s.leader, s.separation, s.bearing
            ),
            None => writeln!(out, "{},{},{},,,", self.tick, self.robot, self.event),
        };
    }
    fn tick(&self) -> u64 {
        self.tick
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{parse_adaptation, parse_trajectory};

    #[test]
    fn an_event_row_names_its_event_and_leaves_what_it_lacks_empty() {
        let mut out = vec![];
        WarningRow {
            tick: 7,
            t: 0.007,
            robot: 2,
            leader: Some(1),
            event: WarningKind::SeparationMismatch,
            separation: Some(3.5),
        }
        .write_csv(&mut out);
        WarningRow {
            tick: 9,
            t: 0.009,
            robot: 2,
            leader: None,
            event: WarningKind::SeparationMismatchEnd,
            separation: None,
        }
        .write_csv(&mut out);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "7,0.007,2,1,separation-mismatch,3.5\n9,0.009,2,,separation-mismatch-end,\n"
        );
        assert_eq!(WARNINGS_HEADER.split(',').count(), 6);
    }

    #[test]
    fn a_non_finite_number_is_refused_naming_line_and_column() {
        let text = format!(
            "{TRAJECTORY_HEADER}\n0,0,0,1,2,3,0,0,1,1,,,0,0,0\n1,0.001,0,NaN,2,3,0,0,1,1,,,0,0,0\n"
        );
        let e = parse_trajectory(&text).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 3: column 4 (x): `NaN` is not a finite number"
        );
        let text = format!("{ADAPTATION_HEADER}\n0,0,0,1,inf,3\n");
        let e = parse_adaptation(&text).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 2: column 5 (w2_norm): `inf` is not a finite number"
        );
        // Huge is not infinite.
        let text = format!("{ADAPTATION_HEADER}\n0,1e300,0,1e308,-1e308,3\n");
        assert_eq!(parse_adaptation(&text).unwrap()[0].w2_norm, Some(-1e308));
    }

    #[test]
    fn rows_round_trip_exactly() {
        let row = TrajectoryRow {
            tick: 7,
            t: 0.007,
            robot: 2,
            state: BodyState {
                x: -2.5,
                y: 1.0 / 3.0,
                theta: 1e-300,
                v: -0.0,
                w: 123456.789,
            },
            u: [f64::MIN_POSITIVE, -1.7e-5],
            formation: Some(FormationError {
                separation: 0.1 + 0.2,
                bearing: -std::f64::consts::PI,
            }),
            e: Some([1.0, 2.0, 3.0]),
        };
        let leader = TrajectoryRow {
            formation: None,
            ..row
        };
        let quiet = TrajectoryRow { e: None, ..row };
        let mut text = format!("{TRAJECTORY_HEADER}\n").into_bytes();
        row.write_csv(&mut text);
        leader.write_csv(&mut text);
        quiet.write_csv(&mut text);
        assert!(
            String::from_utf8_lossy(&text).ends_with(",,\n"),
            "no errors: empty cells"
        );
        let back = parse_trajectory(std::str::from_utf8(&text).unwrap()).unwrap();
        assert_eq!(back, vec![row, leader, quiet]);
        assert_eq!(back[0].state.v.to_bits(), (-0.0f64).to_bits());
    }
}
