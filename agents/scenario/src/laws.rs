//! The registry of the built-in control laws a scenario can pick with `controller = "NAME"` or
//! `controller = { law = "NAME", ... }`.
//!
//! Each law parses and validates its own parameter table (an unknown key is an error naming the
//! robot and the key). To add a law to the built-in agent: implement [`Controller`] and add an
//! entry to [`LAWS`]; `simulate` and `spawn` both build controllers here. A law outside this
//! workspace needs no entry: its own agent process (the `agent-runtime` SDK, or any process that
//! speaks `docs/protocol.md`) is named by the robot's `agent = { command = [...] }`.

use plant::ActuatorModel;
use serde::Deserialize;

use crate::control::ControllerSpec;
use crate::model::{RobotSpec, Scenario};
use agents::adaptation::AdaptiveVoltage;
use agents::follower::{FollowerGains, FollowerLaw};
use agents::leader::{LeaderGains, LeaderLaw};
use agents::path::TrailOffset;
use agents::rbf::RbfLayer;
use agents::trail::{Spacing, TrailLaw, TrailSlot};
use agents::Controller;

/// How a law builds its controller for a robot from its parameter table; the error names the
/// problem with the parameters.
pub type BuildLaw = fn(&Scenario, &RobotSpec, &toml::Table) -> Result<Box<dyn Controller>, String>;

/// A built-in law.
pub struct Law {
    /// Its name in scenarios.
    pub name: &'static str,
    /// What it is, for humans.
    pub summary: &'static str,
    /// Whether it can raise warnings (the run then keeps `warnings.csv`).
    pub warns: bool,
    build: BuildLaw,
}

/// The built-in laws.
pub const LAWS: &[Law] = &[
    Law {
        name: "paper",
        summary: "the paper's leader law (28)-(33) or follower law (4)-(18) by role, with the RBF \
                  network and robust term (13)-(18); parameters: neural_network (bool), k1, k2, \
                  k3, eta1, eta2, eta3 (override the role's gains)",
        warns: false,
        build: paper,
    },
    Law {
        name: "paper-no-nn",
        summary: "`paper` without the RBF estimate and the robust term in u (this robot only)",
        warns: false,
        build: paper_no_nn,
    },
    Law {
        name: "trail",
        summary: "path following for long chains (issue 16): a follower tracks its slot on the \
                  root's reference path (arc length behind the root and lane offset composed \
                  link by link) with the paper's leader law (28)-(33) and its adaptation; the \
                  root runs the paper's leader law; parameters: warn_separation (m, default \
                  0.5), spacing (\"root\", the default, or \"leader\": along each leader's \
                  lane), neural_network (bool), k1, k2, k3, eta1, eta2, eta3 (override the \
                  leader gains)",
        warns: true,
        build: trail,
    },
];

/// The built-in law named `name`.
pub fn law(name: &str) -> Option<&'static Law> {
    LAWS.iter().find(|l| l.name == name)
}

/// The names of the built-in laws, for messages.
pub fn names() -> String {
    LAWS.iter().map(|l| l.name).collect::<Vec<_>>().join(", ")
}

impl Scenario {
    /// Whether a robot runs a built-in law that can raise warnings (the run keeps
    /// `warnings.csv`).
    pub fn may_warn(&self) -> bool {
        self.robots.iter().any(|r| {
            r.controller
                .as_ref()
                .is_some_and(|c| law(&c.law).is_some_and(|l| l.warns))
        })
    }
}

/// The controller `robot`'s law asks for, at its first tick; the error names the law and the
/// problem with its parameters. `robot` need not be one of `scenario.robots` (a follower
/// joining a running simulation), but the scenario gives the gains, network and step.
pub fn try_build_controller(
    scenario: &Scenario,
    robot: &RobotSpec,
) -> Result<Box<dyn Controller>, String> {
    let spec = robot
        .controller
        .clone()
        .unwrap_or_else(|| ControllerSpec::named(LAWS[0].name));
    let law = law(&spec.law).ok_or_else(|| {
        format!(
            "unknown controller `{}` (known: {}; a law of your own needs `agent = {{ command = [...] }}`)",
            spec.law,
            names()
        )
    })?;
    (law.build)(scenario, robot, &spec.params)
        .map_err(|e| format!("controller `{}`: {e}", law.name))
}

/// [`try_build_controller`] for a validated scenario.
///
/// # Panics
/// If the robot's law is not built in or its parameters are invalid (validation refuses both).
pub fn build_controller(scenario: &Scenario, robot: &RobotSpec) -> Box<dyn Controller> {
    try_build_controller(scenario, robot)
        .unwrap_or_else(|e| panic!("robot {}: {e} (the scenario was not validated)", robot.id))
}

/// The parameters of `paper`: each overrides the scenario's value for this robot only.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PaperParams {
    neural_network: Option<bool>,
    k1: Option<f64>,
    k2: Option<f64>,
    k3: Option<f64>,
    eta1: Option<f64>,
    eta2: Option<f64>,
    eta3: Option<f64>,
}

fn params<T: for<'de> Deserialize<'de>>(t: &toml::Table) -> Result<T, String> {
    toml::Value::Table(t.clone())
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())
}

fn paper(s: &Scenario, r: &RobotSpec, t: &toml::Table) -> Result<Box<dyn Controller>, String> {
    paper_law(s, r, params(t)?)
}

fn paper_no_nn(
    s: &Scenario,
    r: &RobotSpec,
    t: &toml::Table,
) -> Result<Box<dyn Controller>, String> {
    let mut p: PaperParams = params(t)?;
    if p.neural_network == Some(true) {
        return Err("`neural_network = true` contradicts the law's name".into());
    }
    p.neural_network = Some(false);
    paper_law(s, r, p)
}

/// The role's gains `$gains` (a `LeaderGains` or a `FollowerGains`, which have the same six
/// fields) with the robot's overrides `$p` applied.
macro_rules! overridden {
    ($ty:ident, $gains:expr, $p:expr) => {{
        let (g, p) = ($gains, &$p);
        $ty {
            k1: p.k1.unwrap_or(g.k1),
            k2: p.k2.unwrap_or(g.k2),
            k3: p.k3.unwrap_or(g.k3),
            eta1: p.eta1.unwrap_or(g.eta1),
            eta2: p.eta2.unwrap_or(g.eta2),
            eta3: p.eta3.unwrap_or(g.eta3),
        }
    }};
}

fn paper_law(
    scenario: &Scenario,
    robot: &RobotSpec,
    p: PaperParams,
) -> Result<Box<dyn Controller>, String> {
    check_gains(&p)?;
    let model = ActuatorModel::new(&scenario.plant.body);
    let layer = RbfLayer::new(&scenario.rbf);
    let h = scenario.step;
    let use_nn = scenario.control.neural_network && p.neural_network != Some(false);
    let voltage = |rates| {
        AdaptiveVoltage::new(
            layer.clone(),
            rates,
            model,
            h,
            use_nn,
            scenario.control.voltage_limit,
        )
    };
    // The leader or the follower law by role.
    Ok(match robot.slot() {
        None => {
            let g = overridden!(LeaderGains, scenario.leader_gains, p);
            Box::new(LeaderLaw::new(
                g,
                scenario.reference.clone(),
                h,
                voltage(g.rates()),
            ))
        }
        Some(slot) => {
            let g = overridden!(FollowerGains, scenario.follower_gains, p);
            Box::new(FollowerLaw::new(
                g,
                slot.separation,
                slot.bearing,
                scenario.plant.body.front_offset,
                h,
                voltage(g.rates()),
            ))
        }
    })
}

/// The parameters of `trail`: the paper's (for the gains and the network) and the warning's.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrailParams {
    /// Warn when the sensed separation differs from the slots' by more than this, in m.
    warn_separation: Option<f64>,
    /// `"root"` (the default) or `"leader"`: along which path each link's spacing is measured.
    spacing: Option<String>,
    neural_network: Option<bool>,
    k1: Option<f64>,
    k2: Option<f64>,
    k3: Option<f64>,
    eta1: Option<f64>,
    eta2: Option<f64>,
    eta3: Option<f64>,
}

/// The default of `warn_separation`, in m: far beyond the slot errors of a tracking chain
/// (centimetres), well within a stalled or lost leader's.
pub const WARN_SEPARATION_M: f64 = 0.5;

/// The offset along the root's path of robot `robot`'s slot (zero for the root), composed link
/// by link up the tree; the error names the robot whose leader is missing or who loops.
pub fn trail_offset(scenario: &Scenario, robot: &RobotSpec) -> Result<TrailOffset, String> {
    Ok(trail_chain(scenario, robot)?
        .iter()
        .fold(TrailOffset::default(), |o, l| TrailOffset {
            behind: o.behind + l.behind,
            lateral: o.lateral + l.lateral,
        }))
}

/// Each link's `S` and `Y` increments from the root down to `robot`
/// ([`TrailOffset::then`] of each link's separation and bearing).
pub fn trail_chain(scenario: &Scenario, robot: &RobotSpec) -> Result<Vec<TrailOffset>, String> {
    let d = scenario.plant.body.front_offset;
    let mut links = vec![];
    let mut at = robot;
    while let Some(slot) = at.slot() {
        if links.len() > scenario.robots.len() {
            return Err(format!("robot {}: its chain of leaders loops", robot.id));
        }
        links.push(TrailOffset::default().then(slot.separation, slot.bearing, d));
        at = scenario.robot(slot.leader).ok_or_else(|| {
            format!(
                "robot {}: leader {} is not a robot of the scenario",
                at.id, slot.leader
            )
        })?;
    }
    links.reverse();
    Ok(links)
}

fn trail(s: &Scenario, r: &RobotSpec, t: &toml::Table) -> Result<Box<dyn Controller>, String> {
    let p: TrailParams = params(t)?;
    let warn = p.warn_separation.unwrap_or(WARN_SEPARATION_M);
    if !(warn.is_finite() && warn > 0.0) {
        return Err(format!(
            "`warn_separation` must be a finite number of metres > 0 (got {warn})"
        ));
    }
    let paper = PaperParams {
        neural_network: p.neural_network,
        k1: p.k1,
        k2: p.k2,
        k3: p.k3,
        eta1: p.eta1,
        eta2: p.eta2,
        eta3: p.eta3,
    };
    let spacing = match p.spacing.as_deref() {
        None | Some("root") => Spacing::Root,
        Some("leader") => Spacing::Leader,
        Some(other) => {
            return Err(format!(
                "`spacing` must be \"root\" or \"leader\" (got \"{other}\")"
            ))
        }
    };
    if r.slot().is_none() {
        // The root tracks the reference itself: the paper's leader law.
        return paper_law(s, r, paper);
    }
    check_gains(&paper)?;
    let g = overridden!(LeaderGains, s.leader_gains, paper);
    Ok(Box::new(TrailLaw::new(
        g,
        TrailSlot {
            chain: trail_chain(s, r)?,
            spacing,
            warn_separation: Some(warn),
        },
        s.plant.body.front_offset,
        s.step,
        voltage(s, &paper, g.rates()),
    )))
}

/// The adaptive voltage law of `scenario` with `rates`, the network on unless the scenario or
/// the robot's parameters turn it off.
fn voltage(
    scenario: &Scenario,
    p: &PaperParams,
    rates: agents::adaptation::AdaptationRates,
) -> AdaptiveVoltage {
    AdaptiveVoltage::new(
        RbfLayer::new(&scenario.rbf),
        rates,
        ActuatorModel::new(&scenario.plant.body),
        scenario.step,
        scenario.control.neural_network && p.neural_network != Some(false),
        scenario.control.voltage_limit,
    )
}

/// Refuses a gain override that is not a finite number >= 0, naming its key.
fn check_gains(p: &PaperParams) -> Result<(), String> {
    for (key, v) in [
        ("k1", p.k1),
        ("k2", p.k2),
        ("k3", p.k3),
        ("eta1", p.eta1),
        ("eta2", p.eta2),
        ("eta3", p.eta3),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("`{key}` must be a finite number >= 0 (got {v})"));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use agents::{Observation, Share};
    use plant::{LeaderSensing, Measurement, OwnMeasurement};

    fn obs(k: u64, follower: bool) -> Observation {
        let t = k as f64 * 0.001;
        let m = Measurement {
            own: OwnMeasurement {
                x: -1.0 + t,
                y: 0.1 * t,
                theta: -0.5 + t,
                v: 2.0 + t,
                w: 0.3 - t,
            },
            sensed: follower.then_some(LeaderSensing {
                separation: 2.1 - t,
                bearing: 2.0 + 0.01 * t,
            }),
        };
        let share = follower.then_some(Share {
            v: 4.0,
            w: 0.5,
            theta: 0.1 + t,
            reference: Some(agents::ReferenceSample {
                tick: k,
                x: 5.0 * t,
                y: 0.0,
                theta: 0.0,
                v: 5.0,
                w: 0.0,
            }),
        });
        Observation::new(k, t, &m, share)
    }

    /// A controller saved at a tick boundary and restored into a fresh one continues bit for bit.
    #[test]
    fn save_and_restore_continue_exactly() {
        let scenario = Scenario::load("wedge-s-curve").unwrap();
        for robot in &scenario.robots {
            let follower = robot.leader.is_some();
            let mut a = build_controller(&scenario, robot);
            for k in 0..50 {
                a.step(&obs(k, follower)).unwrap();
            }
            let saved = a.save();
            let mut b = build_controller(&scenario, robot);
            b.restore(&saved).unwrap();
            for k in 50..100 {
                let (x, y) = (
                    a.step(&obs(k, follower)).unwrap(),
                    b.step(&obs(k, follower)).unwrap(),
                );
                assert_eq!(x.u[0].to_bits(), y.u[0].to_bits());
                assert_eq!(x.u[1].to_bits(), y.u[1].to_bits());
                assert_eq!(x.diagnostics, y.diagnostics);
            }
            assert!(
                b.restore(&saved[1..]).is_err(),
                "a state of the wrong size is refused"
            );
        }
    }

    fn with_controller(robot: &RobotSpec, spec: &str) -> RobotSpec {
        let spec: ControllerSpec = toml::from_str::<toml::Table>(&format!("c = {spec}")).unwrap()
            ["c"]
            .clone()
            .try_into()
            .unwrap();
        RobotSpec {
            controller: Some(spec),
            ..robot.clone()
        }
    }

    fn voltages(scenario: &Scenario, robot: &RobotSpec) -> Vec<[u64; 2]> {
        let mut c = build_controller(scenario, robot);
        let follower = robot.leader.is_some();
        (0..30)
            .map(|k| {
                let u = c.step(&obs(k, follower)).unwrap().u;
                [u[0].to_bits(), u[1].to_bits()]
            })
            .collect()
    }

    #[test]
    fn paper_no_nn_is_the_paper_law_with_the_network_off_and_gains_override_the_role() {
        let scenario = Scenario::load("wedge-s-curve").unwrap();
        for robot in &scenario.robots {
            let no_nn = voltages(&scenario, &with_controller(robot, "\"paper-no-nn\""));
            let off = r#"{ law = "paper", neural_network = false }"#;
            assert_eq!(no_nn, voltages(&scenario, &with_controller(robot, off)));
            assert_ne!(no_nn, voltages(&scenario, robot));
            let same = r#"{ law = "paper", k1 = 5.0, k2 = 5.0, k3 = 15.0 }"#;
            let other = r#"{ law = "paper", k1 = 6.0 }"#;
            if robot.leader.is_some() {
                // The follower gains are k1 = k2 = 5, k3 = 15: overriding them by themselves
                // changes nothing.
                assert_eq!(
                    voltages(&scenario, robot),
                    voltages(&scenario, &with_controller(robot, same))
                );
            }
            assert_ne!(
                voltages(&scenario, robot),
                voltages(&scenario, &with_controller(robot, other))
            );
        }
    }

    #[test]
    fn a_law_refuses_parameters_it_does_not_know_naming_the_key() {
        let scenario = Scenario::load("wedge-s-curve").unwrap();
        let robot = with_controller(&scenario.robots[1], r#"{ law = "paper", gain = 1.0 }"#);
        let err = try_build_controller(&scenario, &robot).err().unwrap();
        assert!(
            err.starts_with("controller `paper`: unknown field `gain`"),
            "{err}"
        );
        let robot = with_controller(
            &scenario.robots[1],
            r#"{ law = "paper-no-nn", neural_network = true }"#,
        );
        let err = try_build_controller(&scenario, &robot).err().unwrap();
        assert!(err.contains("contradicts"), "{err}");
    }

    #[test]
    fn the_trail_law_composes_its_offset_up_the_tree_and_checks_its_parameters() {
        let base = Scenario::load("wedge-s-curve").unwrap();
        let s = crate::formation::generate_with_law(
            &base,
            crate::formation::Shape::Tree,
            7,
            2.0,
            crate::formation::FormationLaw::Trail,
        )
        .resolved();
        // Robot 3 follows 1 follows 0, both at +120 deg: 1.25 m of arc and sqrt(3) m a link.
        let o = trail_offset(&s, s.robot(3).unwrap()).unwrap();
        assert!((o.behind - 2.5).abs() < 1e-12 && (o.lateral - 2.0 * 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(build_controller(&s, s.robot(3).unwrap()).law(), "trail");
        let lanes = with_controller(
            s.robot(3).unwrap(),
            r#"{ law = "trail", spacing = "leader" }"#,
        );
        assert_eq!(build_controller(&s, &lanes).law(), "trail");
        // The root with `trail` runs the paper's leader law.
        let root = with_controller(s.robot(0).unwrap(), "\"trail\"");
        assert_eq!(build_controller(&s, &root).law(), "paper-leader");
        for (bad, says) in [
            (
                r#"{ law = "trail", warn_separation = 0.0 }"#,
                "`warn_separation` must be",
            ),
            (r#"{ law = "trail", k1 = -1.0 }"#, "`k1` must be"),
            (
                r#"{ law = "trail", spacing = "lane" }"#,
                "`spacing` must be",
            ),
            (
                r#"{ law = "trail", offset = 1.0 }"#,
                "unknown field `offset`",
            ),
        ] {
            let r = with_controller(s.robot(3).unwrap(), bad);
            let err = try_build_controller(&s, &r).err().unwrap();
            assert!(
                err.starts_with("controller `trail`: ") && err.contains(says),
                "{err}"
            );
        }
        assert!(s.may_warn());
        assert!(!base.may_warn());
    }
}
