//! Validating a scenario: every rule of its numbers, its strings' and robots' bounds, its leader
//! graph and each robot's law and start; the first problem found is the error.

use bus_types::orchestrator_to_host::check_program_name;
use std::collections::{BTreeMap, BTreeSet};

use crate::control::AgentCommand;
use crate::error::{Cycle, IdList, ScenarioError};
use crate::model::{Scenario, MAX_ROBOT_ID};
use crate::start::check_start;

/// Most Gaussian units an RBF network may have (the paper's has 7).
pub const MAX_RBF_UNITS: usize = 10_000;

/// Most steps a bounded run may take: `2^53`, beyond which `t_k = k h` (an `f64`) can no longer
/// tell two ticks apart.
pub const MAX_TICKS: u64 = 1 << 53;

impl Scenario {
    /// Checks every rule of a scenario; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.check_sizes()?;
        // TOML integers are signed: a larger number could not be written to scenario.toml.
        for (field, value) in [
            ("friction_seed", self.friction_seed),
            ("link.seed", self.link.seed),
            ("link.delay_ticks", self.link.delay_ticks),
        ] {
            if value > i64::MAX as u64 {
                return Err(ScenarioError::OutOfRange {
                    field: field.into(),
                    rule: "<= 9223372036854775807 (a TOML integer)",
                    value: value as f64,
                });
            }
        }
        check_finite(self)?;
        let positive = |field: &str, value: f64| {
            if value > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::OutOfRange {
                    field: field.to_string(),
                    rule: "> 0",
                    value,
                })
            }
        };
        positive("step", self.step)?;
        positive("duration", self.duration)?;
        if self.duration.is_finite() && self.duration / self.step > MAX_TICKS as f64 {
            return Err(ScenarioError::OutOfRange {
                field: "duration".into(),
                rule: "at most 2^53 steps (beyond, t_k = k h can no longer tell ticks apart)",
                value: self.duration,
            });
        }
        if let Some(k) = self.last_tick() {
            let back = k as f64 * self.step;
            if k == 0 || (back - self.duration).abs() > 1e-9 * self.duration.max(1.0) {
                return Err(ScenarioError::StepDoesNotDivide {
                    step: self.step,
                    duration: self.duration,
                });
            }
        }
        let b = &self.plant.body;
        for (field, value) in [
            ("plant.body.wheel_spacing", b.wheel_spacing),
            ("plant.body.wheel_radius", b.wheel_radius),
            ("plant.body.front_offset", b.front_offset),
            ("plant.body.gear_ratio", b.gear_ratio),
            ("plant.body.armature_resistance", b.armature_resistance),
            ("plant.body.back_emf_constant", b.back_emf_constant),
            ("plant.body.torque_constant", b.torque_constant),
            ("plant.body.mass", b.mass),
            ("plant.body.inertia", b.inertia),
            ("rbf.width", self.rbf.width),
            ("leader_gains.k2", self.leader_gains.k2),
            ("plant.sanity.max_voltage", self.plant.sanity.max_voltage),
            ("plant.sanity.max_speed", self.plant.sanity.max_speed),
            (
                "plant.sanity.max_turn_rate",
                self.plant.sanity.max_turn_rate,
            ),
            ("plant.sanity.max_distance", self.plant.sanity.max_distance),
        ] {
            positive(field, value)?;
        }
        positive(
            "plant.body.inertia - mass * front_offset^2",
            b.inertia - b.mass * b.front_offset * b.front_offset,
        )?;
        if plant::ActuatorModel::try_new(b).is_none() {
            return Err(ScenarioError::DegenerateBody {
                constants: format!(
                    "wheel_spacing {}, wheel_radius {}, gear_ratio {}, armature_resistance {}, back_emf_constant {}, torque_constant {}",
                    b.wheel_spacing,
                    b.wheel_radius,
                    b.gear_ratio,
                    b.armature_resistance,
                    b.back_emf_constant,
                    b.torque_constant
                ),
            });
        }
        let at_least_zero = |field: &str, value: f64| {
            if value >= 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::OutOfRange {
                    field: field.to_string(),
                    rule: ">= 0",
                    value,
                })
            }
        };
        for (field, value) in [
            ("leader_gains.eta1", self.leader_gains.eta1),
            ("leader_gains.eta2", self.leader_gains.eta2),
            ("leader_gains.eta3", self.leader_gains.eta3),
            ("follower_gains.eta1", self.follower_gains.eta1),
            ("follower_gains.eta2", self.follower_gains.eta2),
            ("follower_gains.eta3", self.follower_gains.eta3),
        ] {
            // A negative adaptation rate unlearns: the estimates run away from the error.
            at_least_zero(field, value)?;
        }
        if self.rbf.centre_min > self.rbf.centre_max {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.centre_min".into(),
                rule: "<= rbf.centre_max",
                value: self.rbf.centre_min,
            });
        }
        if let Some(lc) = self.plant.load_change {
            at_least_zero("plant.load_change.at", lc.at)?;
            positive("plant.load_change.mass", lc.mass)?;
            positive(
                "plant.load_change.inertia - mass * front_offset^2",
                lc.inertia - lc.mass * b.front_offset * b.front_offset,
            )?;
        }
        if self.rbf.units == 0 {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.units".into(),
                rule: ">= 1",
                value: 0.0,
            });
        }
        let p = self.link.drop_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(ScenarioError::OutOfRange {
                field: "link.drop_probability".into(),
                rule: "in [0, 1]",
                value: p,
            });
        }
        if self.rbf.units > MAX_RBF_UNITS {
            return Err(ScenarioError::OutOfRange {
                field: "rbf.units".into(),
                rule: "<= 10000",
                value: self.rbf.units as f64,
            });
        }
        if let Some(limit) = self.control.voltage_limit {
            positive("control.voltage_limit", limit)?;
        }
        for (field, schedule) in self.reference.schedules() {
            check_schedule(field, schedule)?;
        }
        self.validate_robots()
    }

    /// The bounds of [`crate::limits`]: robots, then strings; first, so that nothing costly
    /// runs on a scenario beyond them.
    fn check_sizes(&self) -> Result<(), ScenarioError> {
        use crate::limits::{check_string, check_value_strings, MAX_NAME_BYTES};
        crate::limits::check_robot_count(self.robots.len())?;
        check_string(|| "name".into(), &self.name, MAX_NAME_BYTES)?;
        for r in &self.robots {
            if let Some(c) = &r.controller {
                check_string(
                    || format!("robot {}: controller", r.id),
                    &c.law,
                    MAX_NAME_BYTES,
                )?;
                for (k, v) in &c.params {
                    let at = || format!("robot {}: controller.{k}", r.id);
                    check_string(
                        || format!("robot {}: controller: a key", r.id),
                        k,
                        MAX_NAME_BYTES,
                    )?;
                    check_value_strings(&at(), v)?;
                }
            }
            if let Some(a) = &r.agent {
                check_agent_strings(&format!("robot {}: agent", r.id), a)?;
            }
        }
        for (i, g) in self.groups.iter().enumerate() {
            if let Some(a) = &g.agent {
                check_agent_strings(&format!("groups[{i}].agent"), a)?;
            }
        }
        Ok(())
    }

    fn validate_robots(&self) -> Result<(), ScenarioError> {
        if self.robots.is_empty() {
            return Err(ScenarioError::NoRobots);
        }
        let mut leaders = BTreeMap::new();
        for r in &self.robots {
            if r.id > MAX_ROBOT_ID {
                return Err(ScenarioError::IdTooLarge {
                    id: r.id,
                    max: MAX_ROBOT_ID,
                });
            }
            if leaders.insert(r.id, r.leader).is_some() {
                return Err(ScenarioError::DuplicateId { id: r.id });
            }
        }
        let known = IdList(leaders.keys().copied().collect());
        self.check_groups(&known)?;
        for r in &self.robots {
            let own = match &r.agent {
                Some(a) => Some(a),
                // A member of a group with a program of its own runs it.
                None => self.group_of(r.id).and_then(|(_, g)| g.agent.as_ref()),
            };
            match own {
                Some(a) if r.agent.is_some() => {
                    check_agent(a).map_err(|problem| ScenarioError::Controller {
                        robot: r.id,
                        problem,
                    })?
                }
                // Its own process builds and checks its law.
                Some(_) => {}
                None => {
                    if let Err(problem) = crate::laws::try_build_controller(self, r) {
                        return Err(ScenarioError::Controller {
                            robot: r.id,
                            problem,
                        });
                    }
                }
            }
            match r.leader {
                Some(l) if l == r.id => return Err(ScenarioError::FollowsItself { robot: r.id }),
                Some(l) if !leaders.contains_key(&l) => {
                    return Err(ScenarioError::UnknownLeader {
                        robot: r.id,
                        leader: l,
                        known: known.clone(),
                    })
                }
                Some(_) => {
                    if r.separation.is_none() {
                        return Err(ScenarioError::MissingFollowerField {
                            robot: r.id,
                            field: "separation",
                        });
                    }
                    if r.bearing_deg.is_none() {
                        return Err(ScenarioError::MissingFollowerField {
                            robot: r.id,
                            field: "bearing_deg",
                        });
                    }
                }
                None => {
                    for (field, set) in [
                        ("separation", r.separation.is_some()),
                        ("bearing_deg", r.bearing_deg.is_some()),
                    ] {
                        if set {
                            return Err(ScenarioError::FieldWithoutLeader { robot: r.id, field });
                        }
                    }
                }
            }
        }
        for r in &self.robots {
            let slot = r.separation.zip(r.bearing_deg);
            check_start(&self.plant.sanity, Some(&r.pose), slot).map_err(|problem| {
                ScenarioError::BadStart {
                    robot: r.id,
                    problem,
                }
            })?;
        }
        if leaders.values().all(Option::is_some) {
            return Err(ScenarioError::NoLeaderlessRobot);
        }
        // Walk up from every robot; a walk that revisits a robot has found a cycle. A walk stops
        // at a robot an earlier walk found to reach a root (each robot is walked through once: a
        // column of 4096 robots is not walked 4096 times).
        let mut rooted = BTreeSet::new();
        for &start in leaders.keys() {
            let mut path = vec![start];
            let mut seen = BTreeSet::from([start]);
            let mut at = start;
            while let Some(Some(next)) = leaders.get(&at) {
                if rooted.contains(next) {
                    break;
                }
                path.push(*next);
                if !seen.insert(*next) {
                    let from = path.iter().position(|id| id == next).unwrap_or(0);
                    return Err(ScenarioError::LeaderCycle(Cycle(path[from..].to_vec())));
                }
                at = *next;
            }
            rooted.extend(path);
        }
        Ok(())
    }
}

impl Scenario {
    /// The rules of `[[groups]]`: each names robots of the scenario (`known`), none twice, none
    /// in two groups; a member names no `agent` other than its group's; a group's own program is
    /// a command line (a group runs on the plant's host).
    fn check_groups(&self, known: &IdList) -> Result<(), ScenarioError> {
        let mut placed: BTreeMap<u32, usize> = BTreeMap::new();
        for (index, g) in self.groups.iter().enumerate() {
            let bad = |problem: String| ScenarioError::Group {
                index,
                robots: IdList(g.robots.clone()).shown_at_most(8),
                problem,
            };
            if g.robots.is_empty() {
                return Err(bad(
                    "a group needs `robots = [ID, ...]`, at least one".into()
                ));
            }
            if let Some(a) = &g.agent {
                check_agent(a).map_err(&bad)?;
                if a.command.is_empty() {
                    return Err(bad(format!(
                        "`agent` names only `program = {:?}`, a program of another host; a group runs on the plant's host: give it `command = [...]` (a robot on another host runs alone)",
                        a.program.as_deref().unwrap_or_default()
                    )));
                }
            }
            for &id in &g.robots {
                let Some(r) = self.robot(id) else {
                    return Err(bad(format!(
                        "robot {id} is not a robot of the scenario (robots: {known})"
                    )));
                };
                if let Some(first) = placed.insert(id, index) {
                    return Err(bad(match first == index {
                        true => format!("robot {id} is named twice"),
                        false => format!(
                            "robot {id} is in groups[{first}] already (a robot runs in one process)"
                        ),
                    }));
                }
                if let Some(own) = &r.agent {
                    if g.agent.as_ref() != Some(own) {
                        return Err(bad(format!(
                            "robot {id} names an `agent` of its own, another than the group's ({}): the group's process runs it; leave its `agent` out, or take it out of the group",
                            match &g.agent {
                                Some(a) => format!("`{}`", a.command.join(" ")),
                                None => "the built-in agent".into(),
                            }
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The bounds of an agent command's strings; `at` names it (`robot 2: agent`).
fn check_agent_strings(at: &str, a: &AgentCommand) -> Result<(), ScenarioError> {
    use crate::limits::{check_string, MAX_STRING_BYTES};
    for (i, word) in a.command.iter().enumerate() {
        check_string(|| format!("{at}.command[{i}]"), word, MAX_STRING_BYTES)?;
    }
    for (k, v) in &a.env {
        check_string(|| format!("{at}.env: a key"), k, MAX_STRING_BYTES)?;
        check_string(|| format!("{at}.env.{k}"), v, MAX_STRING_BYTES)?;
    }
    Ok(())
}

/// The shape of an agent command: a command line with a program, or a program name for
/// another host; the problem as the message says it.
fn check_agent(a: &AgentCommand) -> Result<(), String> {
    if a.command.is_empty() && a.program.is_none() {
        return Err("`agent` needs `command = [...]` (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"]) or, on another host, `program = \"NAME\"`".into());
    }
    if a.command.first().is_some_and(|p| p.is_empty()) {
        return Err("`agent.command` needs a program (e.g. [\"python3\", \"-m\", \"formation_agent.paper\"])".into());
    }
    if let Some(p) = a
        .program
        .as_ref()
        .filter(|p| check_program_name(p).is_err())
    {
        return Err(format!("`agent.program = {p:?}` is not a program name: use 1 to 32 letters, digits, `-` or `_`"));
    }
    Ok(())
}

/// Every float of the scenario must be finite, except an unbounded `duration`.
fn check_finite(s: &Scenario) -> Result<(), ScenarioError> {
    fn walk(v: &toml::Value, path: &str) -> Result<(), ScenarioError> {
        match v {
            toml::Value::Float(f)
                if !(f.is_finite() || path == "duration" && *f == f64::INFINITY) =>
            {
                Err(ScenarioError::NonFinite {
                    field: path.to_string(),
                    value: *f,
                })
            }
            toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                walk(v, &p)
            }),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .try_for_each(|(i, v)| walk(v, &format!("{path}[{i}]"))),
            _ => Ok(()),
        }
    }
    let value = toml::Value::try_from(s).map_err(|e| ScenarioError::Syntax(e.to_string()))?;
    walk(&value, "")
}

fn check_schedule(
    field: &'static str,
    s: &[agents::reference::Piece],
) -> Result<(), ScenarioError> {
    let bad = |problem: String| Err(ScenarioError::BadSchedule { field, problem });
    let Some(last) = s.last() else {
        return bad("needs at least one piece".into());
    };
    if last.until.is_some() {
        return bad("the last piece must have no `until` (it holds to the end)".into());
    }
    let mut prev = f64::NEG_INFINITY;
    for (i, p) in s[..s.len() - 1].iter().enumerate() {
        match p.until {
            None => return bad(format!("piece {i} has no `until` but is not the last")),
            Some(u) if u <= prev => {
                return bad(format!(
                    "piece {i}: `until` = {u} s is not after the previous piece's {prev} s"
                ))
            }
            Some(u) => prev = u,
        }
    }
    Ok(())
}
