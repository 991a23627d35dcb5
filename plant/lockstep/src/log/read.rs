//! The one typed reader of the run's CSV logs: `trajectory.csv`, `adaptation.csv`, `link.csv`
//! and `membership.csv`, on the `csv` crate with a serde record per file.
//!
//! Every reader of a log (replay in `orchestrator view`, `plot`, `report`, the summaries, the
//! log repair and the tests) goes through here, so a log is parsed one way only. The records
//! mirror the header of their file column by column and are read by position, after the header
//! line is checked to be exactly the writer's ([`super::TRAJECTORY_HEADER`] and the others), so
//! a log of another layout is refused by its header, not misread. Numbers must be finite: a run
//! never logs NaN or infinities (the plant stops first), and no reader has a meaning for them.
//!
//! Reading is exact: the writer prints every `f64` in shortest round-trip form and the `csv`
//! crate hands the cell to Rust's `f64` parser, so `parse(write(row)) == row` bit for bit
//! (`rows_round_trip_exactly` in `schema.rs`).

use serde::de::DeserializeOwned;
use serde::Deserialize;

use super::{
    AdaptationRow, LinkRow, MembershipEvent, MembershipRow, TrajectoryRow, ADAPTATION_HEADER,
    LINK_HEADER, MEMBERSHIP_HEADER, TRAJECTORY_HEADER,
};
use plant::{BodyState, FormationError};

/// Why a log could not be read: the line (1-based) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {problem}")]
pub struct ParseError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub problem: String,
}

/// One line of `trajectory.csv`, column by column (docs/model.md §8).
#[derive(Debug, Deserialize)]
struct TrajectoryRecord {
    tick: u64,
    t: f64,
    robot: u32,
    x: f64,
    y: f64,
    theta: f64,
    v: f64,
    omega: f64,
    u_r: f64,
    u_l: f64,
    sep_err: Option<f64>,
    bearing_err: Option<f64>,
    e1: Option<f64>,
    e2: Option<f64>,
    e3: Option<f64>,
}

impl TryFrom<TrajectoryRecord> for TrajectoryRow {
    type Error = String;
    fn try_from(r: TrajectoryRecord) -> Result<Self, String> {
        let formation = match (r.sep_err, r.bearing_err) {
            (Some(separation), Some(bearing)) => Some(FormationError {
                separation,
                bearing,
            }),
            (None, None) => None,
            _ => return Err("sep_err and bearing_err must both be given or both empty".into()),
        };
        let e = match (r.e1, r.e2, r.e3) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            (None, None, None) => None,
            _ => return Err("e1, e2 and e3 must all be given or all empty".into()),
        };
        Ok(TrajectoryRow {
            tick: r.tick,
            t: r.t,
            robot: r.robot,
            state: BodyState {
                x: r.x,
                y: r.y,
                theta: r.theta,
                v: r.v,
                w: r.omega,
            },
            u: [r.u_r, r.u_l],
            formation,
            e,
        })
    }
}

/// One line of `adaptation.csv`.
#[derive(Debug, Deserialize)]
struct AdaptationRecord {
    tick: u64,
    t: f64,
    robot: u32,
    w1_norm: Option<f64>,
    w2_norm: Option<f64>,
    rho_hat: Option<f64>,
}

impl TryFrom<AdaptationRecord> for AdaptationRow {
    type Error = String;
    fn try_from(r: AdaptationRecord) -> Result<Self, String> {
        Ok(AdaptationRow {
            tick: r.tick,
            t: r.t,
            robot: r.robot,
            w1_norm: r.w1_norm,
            w2_norm: r.w2_norm,
            rho_hat: r.rho_hat,
        })
    }
}

/// One line of `link.csv`.
#[derive(Debug, Deserialize)]
struct LinkRecord {
    tick: u64,
    t: f64,
    robot: u32,
    leader: u32,
    sent_tick: Option<u64>,
    age_ticks: Option<u64>,
}

impl TryFrom<LinkRecord> for LinkRow {
    type Error = String;
    fn try_from(r: LinkRecord) -> Result<Self, String> {
        match (r.sent_tick, r.age_ticks) {
            (Some(s), Some(age)) if r.tick.checked_sub(s) == Some(age) => {}
            (None, None) => {}
            (Some(s), Some(age)) => {
                return Err(format!(
                    "age_ticks {age} is not tick {} - sent_tick {s}",
                    r.tick
                ))
            }
            _ => return Err("sent_tick and age_ticks must both be given or both empty".into()),
        }
        Ok(LinkRow {
            tick: r.tick,
            t: r.t,
            robot: r.robot,
            leader: r.leader,
            sent: r.sent_tick,
        })
    }
}

/// One line of `membership.csv`.
#[derive(Debug, Deserialize)]
struct MembershipRecord {
    tick: u64,
    robot: u32,
    event: MembershipEvent,
    leader: Option<u32>,
    separation: Option<f64>,
    bearing: Option<f64>,
}

impl TryFrom<MembershipRecord> for MembershipRow {
    type Error = String;
    fn try_from(r: MembershipRecord) -> Result<Self, String> {
        let slot = match (r.leader, r.separation, r.bearing) {
            (Some(leader), Some(separation), Some(bearing)) => Some(plant::Slot {
                leader,
                separation,
                bearing,
            }),
            (None, None, None) => None,
            _ => {
                return Err("leader, separation and bearing must all be given or all empty".into())
            }
        };
        match (r.event, slot) {
            (MembershipEvent::Left, Some(_)) => Err("a `left` row has no leader or slot".into()),
            (MembershipEvent::Joined | MembershipEvent::Relinked, None) => Err(format!(
                "a `{}` row needs leader, separation and bearing",
                r.event
            )),
            (event, slot) => Ok(MembershipRow {
                tick: r.tick,
                robot: r.robot,
                event,
                slot,
            }),
        }
    }
}

/// Reads the rows of a log under `header` from `text`: each line into a `Rec`, then into a
/// `Row`. Errors name the line and, where the `csv` crate knows it, the column by number and
/// name: ``line 3: column 4 (x): `NaN` is not a finite number``.
fn read<Rec, Row>(text: &str, header: &str) -> Result<Vec<Row>, ParseError>
where
    Rec: DeserializeOwned,
    Row: TryFrom<Rec, Error = String>,
{
    let first = text.lines().next();
    match first {
        Some(h) if h == header => {}
        Some(h) => {
            return Err(ParseError {
                line: 1,
                problem: format!("header is `{h}`, expected `{header}`"),
            })
        }
        None => {
            return Err(ParseError {
                line: 1,
                problem: "the file is empty (no header)".into(),
            })
        }
    }
    let names: Vec<&str> = header.split(',').collect();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut record = csv::StringRecord::new();
    let mut rows = Vec::new();
    loop {
        let line = reader.position().line() as usize;
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                return Err(ParseError {
                    line,
                    problem: e.to_string(),
                })
            }
        }
        let line = record.position().map_or(line, |p| p.line() as usize);
        let bad = |problem: String| ParseError { line, problem };
        if record.len() != names.len() {
            return Err(bad(format!(
                "{} cells, expected {}",
                record.len(),
                names.len()
            )));
        }
        // No column of any log holds NaN or an infinity, so a cell that reads as one is refused
        // here, naming its column, before the record is typed.
        for (j, cell) in record.iter().enumerate() {
            if cell.parse::<f64>().is_ok_and(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "column {} ({}): `{cell}` is not a finite number",
                    j + 1,
                    names[j]
                )));
            }
        }
        let rec: Rec = record.deserialize(None).map_err(|e| {
            let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
                return bad(e.to_string());
            };
            // serde's own errors (an unknown variant) carry no column: it is the cell the
            // message quotes.
            let quoted = || {
                record.iter().position(|c| {
                    !c.is_empty() && err.kind().to_string().contains(&format!("`{c}`"))
                })
            };
            let Some(j) = err.field().map(|f| f as usize).or_else(quoted) else {
                return bad(err.kind().to_string());
            };
            let name = names.get(j).copied().unwrap_or("?");
            let cell = record.get(j).unwrap_or("");
            match err.kind() {
                csv::DeserializeErrorKind::Message(m) => {
                    bad(format!("column {} ({name}): {m}", j + 1))
                }
                kind => bad(format!("column {} ({name}): `{cell}`: {kind}", j + 1)),
            }
        })?;
        rows.push(Row::try_from(rec).map_err(bad)?);
    }
    Ok(rows)
}

/// Parses the text of a `trajectory.csv` (docs/model.md §8) back into rows, exactly. Every
/// number must be finite.
pub fn parse_trajectory(text: &str) -> Result<Vec<TrajectoryRow>, ParseError> {
    read::<TrajectoryRecord, _>(text, TRAJECTORY_HEADER)
}

/// Parses the text of an `adaptation.csv` back into rows.
pub fn parse_adaptation(text: &str) -> Result<Vec<AdaptationRow>, ParseError> {
    read::<AdaptationRecord, _>(text, ADAPTATION_HEADER)
}

/// Parses the text of a `link.csv` back into rows.
pub fn parse_link(text: &str) -> Result<Vec<LinkRow>, ParseError> {
    read::<LinkRecord, _>(text, LINK_HEADER)
}

/// Parses the text of a `membership.csv` back into rows.
pub fn parse_membership(text: &str) -> Result<Vec<MembershipRow>, ParseError> {
    read::<MembershipRecord, _>(text, MEMBERSHIP_HEADER)
}

/// The tick (first cell) of each complete row of a log's tail, with the byte offset where the
/// row starts, skipping the tail's first line (the header, or a line cut by where the tail
/// starts). A row whose first cell is not a tick is skipped. What the log repair reads.
pub fn row_ticks(tail: &[u8]) -> Vec<(usize, u64)> {
    tail_rows(tail, 0)
        .into_iter()
        .map(|r| (r.at, r.tick))
        .collect()
}

/// A complete row of a log's tail ([`tail_rows`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TailRow {
    /// Where it starts in the tail.
    pub at: usize,
    /// Its tick (first cell).
    pub tick: u64,
    /// Whether its cell of the asked column is non-empty.
    pub filled: bool,
}

/// The complete rows of a log's tail, as [`row_ticks`], each with whether its cell `column`
/// (0-based) is filled (`trajectory.csv`'s `sep_err`: the robot is a follower).
pub fn tail_rows(tail: &[u8], column: usize) -> Vec<TailRow> {
    let complete = match tail.iter().rposition(|b| *b == b'\n') {
        Some(i) => &tail[..=i],
        None => return Vec::new(),
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(complete);
    let mut record = csv::ByteRecord::new();
    let mut out = Vec::new();
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            // A cut quote or bad bytes: no more whole rows to read.
            Err(_) => break,
        }
        let tick = record
            .get(0)
            .and_then(|c| std::str::from_utf8(c).ok())
            .and_then(|c| c.parse::<u64>().ok());
        if let (Some(tick), Some(p)) = (tick, record.position()) {
            out.push(TailRow {
                at: p.byte() as usize,
                tick,
                filled: record.get(column).is_some_and(|c| !c.is_empty()),
            });
        }
    }
    out
}

/// The tick (first cell) of a log line, if the line has one followed by a comma: `70` of
/// `70,0.07,4,-1.52`, nothing of `7` (a line cut inside its first cell).
pub fn line_tick(line: &[u8]) -> Option<u64> {
    let comma = line.iter().position(|b| *b == b',')?;
    std::str::from_utf8(&line[..comma]).ok()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_row_and_a_wrong_header_are_named() {
        let e = parse_adaptation("tick,t,robot\n").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.problem.starts_with("header is `tick,t,robot`"), "{e}");
        let e =
            parse_adaptation(&format!("{ADAPTATION_HEADER}\n0,0,0,1,2,3\n0,0,1\n")).unwrap_err();
        assert_eq!(e.to_string(), "line 3: 3 cells, expected 6");
        let e = parse_adaptation(&format!("{ADAPTATION_HEADER}\nx,0,0,1,2,3\n")).unwrap_err();
        assert!(
            e.to_string().starts_with("line 2: column 1 (tick): `x`: "),
            "{e}"
        );
    }

    #[test]
    fn membership_rows_read_back() {
        let text = format!(
            "{MEMBERSHIP_HEADER}\n5,3,joined,2,2,-2.0943951023931953\n9,3,left,,,\n9,4,relinked,0,1.5,3.14\n"
        );
        let rows = parse_membership(&text).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].event, MembershipEvent::Joined);
        assert_eq!(rows[0].slot.unwrap().leader, 2);
        assert_eq!(rows[1].slot, None);
        assert_eq!(rows[2].event, MembershipEvent::Relinked);
        let e = parse_membership(&format!("{MEMBERSHIP_HEADER}\n5,3,joined,,,\n")).unwrap_err();
        assert!(e.problem.contains("needs leader"), "{e}");
        let e = parse_membership(&format!("{MEMBERSHIP_HEADER}\n5,3,flew,,,\n")).unwrap_err();
        assert!(e.problem.starts_with("column 3 (event)"), "{e}");
    }

    #[test]
    fn a_line_has_a_tick_only_before_its_first_comma() {
        assert_eq!(line_tick(b"70,0.07,4,-1.52"), Some(70));
        assert_eq!(line_tick(b"7"), None);
        assert_eq!(line_tick(b"tick,t"), None);
        let rows = tail_rows(b"tick,a,b\n0,1,\n0,2,x\n1,", 2);
        assert_eq!(
            rows.iter().map(|r| r.filled).collect::<Vec<_>>(),
            [false, true]
        );
    }

    #[test]
    fn row_ticks_skip_the_first_line_and_a_cut_one() {
        let tail = b"ck,robot\n0,0\n0,1\n1,0\n1,";
        assert_eq!(row_ticks(tail), vec![(9, 0), (13, 0), (17, 1)]);
        assert_eq!(row_ticks(b"tick,robot\n"), vec![]);
    }
}
