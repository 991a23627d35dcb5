//! The bounds of a scenario's size, in one place: the bytes of its text (checked before it is
//! read or parsed), its robots, and its free strings. Every scenario that enters a process goes
//! through them: a file ([`crate::Scenario::load`] stats it first), a text received over the
//! network ([`check_text_size`], then [`crate::Scenario::from_toml`], which checks it again).
//!
//! The largest scenario a run writes, the resolved `scenario.toml` of [`MAX_ROBOTS`] robots with
//! every default filled in, is about 2.9 MB: it is read back by the agents and by
//! `simulate --scenario`, so [`MAX_SCENARIO_BYTES`] leaves it room.

use crate::error::{ScenarioError, ScenarioFileError};
use crate::model::MAX_ROBOT_ID;

/// Most bytes a scenario's text may have: 4 MiB. Parsed in about 0.6 s; more is refused
/// before it is read.
pub const MAX_SCENARIO_BYTES: u64 = 4 << 20;

/// Most robots a scenario may hold: ids 0 to [`MAX_ROBOT_ID`] (a co-simulation holds fewer:
/// the bus's `bus_types::MAX_ROBOTS`).
pub const MAX_ROBOTS: usize = MAX_ROBOT_ID as usize + 1;

/// Most bytes of a name: the scenario's `name`, a robot's `controller` law.
pub const MAX_NAME_BYTES: usize = 256;

/// Most bytes of any other string of a scenario: each word of a robot's `agent.command`, each
/// key and value of its `agent.env`, each string among its controller's parameters (a path
/// fits: Linux's `PATH_MAX` is 4096).
pub const MAX_STRING_BYTES: usize = 4096;

/// Refuses a scenario text longer than [`MAX_SCENARIO_BYTES`], before it is parsed; `origin`
/// names it in the error (a file, `scenario from host B`).
pub fn check_text_size(text: &str, origin: &str) -> Result<(), ScenarioFileError> {
    check_len(text.len() as u64, origin)
}

/// Refuses a scenario of `bytes` bytes (a file's size, a message's length) beyond
/// [`MAX_SCENARIO_BYTES`]; `origin` names it in the error.
pub fn check_len(bytes: u64, origin: &str) -> Result<(), ScenarioFileError> {
    if bytes <= MAX_SCENARIO_BYTES {
        return Ok(());
    }
    Err(ScenarioFileError {
        origin: origin.to_string(),
        problem: ScenarioError::TooLarge {
            bytes,
            max: MAX_SCENARIO_BYTES,
        },
    })
}

/// Refuses more than [`MAX_ROBOTS`] robots.
pub fn check_robot_count(count: usize) -> Result<(), ScenarioError> {
    if count <= MAX_ROBOTS {
        return Ok(());
    }
    Err(ScenarioError::TooManyRobots {
        count,
        max: MAX_ROBOTS,
        holder: "a scenario may hold",
    })
}

/// Refuses `value` of key `field` when it is longer than `max` bytes.
pub fn check_string(
    field: impl FnOnce() -> String,
    value: &str,
    max: usize,
) -> Result<(), ScenarioError> {
    if value.len() <= max {
        return Ok(());
    }
    Err(ScenarioError::TooLong {
        field: field(),
        bytes: value.len(),
        max,
    })
}

/// Every string inside a TOML value, with its dotted key under `at`.
pub(crate) fn check_value_strings(at: &str, value: &toml::Value) -> Result<(), ScenarioError> {
    match value {
        toml::Value::String(s) => check_string(|| at.to_string(), s, MAX_STRING_BYTES),
        toml::Value::Array(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| check_value_strings(&format!("{at}[{i}]"), v)),
        toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
            check_string(|| format!("{at}: a key"), k, MAX_NAME_BYTES)?;
            check_value_strings(&format!("{at}.{k}"), v)
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::{generate_with_law, FormationLaw, Shape};
    use crate::Scenario;

    #[test]
    fn a_text_is_refused_beyond_the_limit_only_naming_its_origin() {
        let at = "#".repeat(MAX_SCENARIO_BYTES as usize);
        assert_eq!(check_text_size(&at, "host B"), Ok(()));
        let e = check_text_size(&format!("{at}#"), "scenario from host B").unwrap_err();
        assert_eq!(
            e.to_string(),
            "scenario from host B: the scenario is 4194305 bytes, more than the 4194304 bytes (4 MiB) a scenario may have"
        );
        // `from_toml` checks it too, before it parses.
        let e = Scenario::from_toml(&format!("{at}#"), "big.toml").unwrap_err();
        assert!(matches!(e.problem, ScenarioError::TooLarge { .. }), "{e}");
    }

    #[test]
    fn the_largest_resolved_scenario_a_run_writes_reads_back() {
        // Every default filled in, the long numbers of a chain's far poses and drawn frictions.
        let base = Scenario::load("wedge-s-curve").unwrap();
        for (shape, law) in [
            (Shape::Column, FormationLaw::Trail),
            (Shape::Wedge, FormationLaw::Paper),
        ] {
            let s = generate_with_law(&base, shape, MAX_ROBOTS as u32, 2.0, law).resolved();
            let text = s.to_toml();
            assert!(
                (text.len() as u64) < MAX_SCENARIO_BYTES * 3 / 4,
                "{shape}: {} bytes",
                text.len()
            );
            let again = Scenario::from_toml(&text, "scenario.toml").unwrap();
            assert_eq!(again.robots.len(), MAX_ROBOTS);
        }
    }

    #[test]
    fn a_long_chain_is_checked_for_cycles_once_per_robot() {
        // A column of 4096 robots: walking up from every robot was 8 M steps.
        let base = Scenario::load("wedge-s-curve").unwrap();
        let s = generate_with_law(
            &base,
            Shape::Column,
            MAX_ROBOTS as u32,
            2.0,
            FormationLaw::Paper,
        );
        let started = std::time::Instant::now();
        s.validate().unwrap();
        let took = started.elapsed();
        assert!(took < std::time::Duration::from_secs(1), "{took:?}");
        // And a cycle behind a long chain is still found.
        let mut looped = s.clone();
        // Robot 2 follows robot 4095, which leads back to robot 3 and so to 2.
        looped.robots[2].leader = Some(4095);
        let e = looped.validate().unwrap_err();
        assert!(matches!(e, ScenarioError::LeaderCycle(_)), "{e}");
    }
}
