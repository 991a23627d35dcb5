//! Reading what a run wrote: files with their path in every panic, and logs checked for whole
//! ticks.

use std::path::Path;

use crate::{parse_adaptation, parse_link, parse_trajectory, TrajectoryRow};

/// Reads a file as text, with its path in the panic message.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Rows of a `trajectory.csv`.
pub fn read_rows(path: &Path) -> Vec<TrajectoryRow> {
    parse_trajectory(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Checks that a (possibly partial) CSV log of a run of `robots` robots holds whole ticks only:
/// it ends with a newline, and its rows are ticks `0, 1, ..., n-1` with every robot in each, in
/// id order. Returns `n`.
pub fn assert_whole_ticks(path: &Path, robots: &[u32]) -> u64 {
    let text = read(path);
    assert!(
        text.ends_with('\n'),
        "{} ends inside a line: {:?}",
        path.display(),
        &text[text.len().saturating_sub(80)..]
    );
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let ticks: Vec<(u64, u32)> = match name {
        "trajectory.csv" => parse_trajectory(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .iter()
            .map(|r| (r.tick, r.robot))
            .collect(),
        "adaptation.csv" => parse_adaptation(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .iter()
            .map(|r| (r.tick, r.robot))
            .collect(),
        _ => parse_link(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .iter()
            .map(|r| (r.tick, r.robot))
            .collect(),
    };
    assert_eq!(
        ticks.len() % robots.len(),
        0,
        "{}: {} rows are not whole ticks of {} robots",
        path.display(),
        ticks.len(),
        robots.len()
    );
    for (i, chunk) in ticks.chunks(robots.len()).enumerate() {
        let want: Vec<(u64, u32)> = robots.iter().map(|r| (i as u64, *r)).collect();
        assert_eq!(chunk, want.as_slice(), "{}: tick {i}", path.display());
    }
    (ticks.len() / robots.len()) as u64
}

/// The lines of `csv` (a `trajectory.csv`) whose robot is in `ids`, as written (for byte-for-byte
/// comparisons); the rows are read by the logs' one reader.
pub fn lines_of(csv: &str, ids: &[u32]) -> Vec<String> {
    let rows = parse_trajectory(csv).unwrap_or_else(|e| panic!("trajectory.csv: {e}"));
    csv.lines()
        .skip(1)
        .zip(rows)
        .filter(|(_, r)| ids.contains(&r.robot))
        .map(|(l, _)| l.to_string())
        .collect()
}
