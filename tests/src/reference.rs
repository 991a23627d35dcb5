//! Runs in this process: the reference run of a scenario, and what the command-line flags make of
//! one.

use crate::{Cli, CliCommand, ReferenceRun, Scenario, TrajectoryRow};

/// Every row of a scenario run in this process, optionally shortened to `duration` s.
pub fn reference_rows(scenario: &str, duration: Option<f64>) -> Vec<TrajectoryRow> {
    let mut s = Scenario::load(scenario).expect("built-in scenario loads");
    if let Some(d) = duration {
        s.duration = d;
    }
    rows_of(&s)
}

/// Every row of a reference run configured by `simulate` flags (without `--out`).
pub fn reference_rows_of(flags: &[&str]) -> Vec<TrajectoryRow> {
    let s = resolve_flags("simulate", flags)
        .expect("valid simulate flags")
        .expect("scenario resolves");
    rows_of(&s)
}

fn rows_of(s: &Scenario) -> Vec<TrajectoryRow> {
    let mut run = ReferenceRun::new(s);
    let mut rows = Vec::new();
    while run.step(&mut rows).expect("controllers step") {}
    rows
}

/// What `orchestrator <verb> <flags>` (`simulate` or `spawn`) makes of its flags, without
/// running anything: clap's message when they do not parse, else the scenario they resolve to,
/// or the message saying why there is none.
pub fn resolve_flags(verb: &str, flags: &[&str]) -> Result<Result<Scenario, String>, String> {
    use clap::Parser as _;
    let argv = ["orchestrator", verb]
        .into_iter()
        .chain(flags.iter().copied());
    let cli = Cli::try_parse_from(argv).map_err(|e| e.to_string())?;
    let scenario = match cli.command {
        CliCommand::Simulate(args) => args.scenario.resolve(),
        CliCommand::Spawn(args) => args.scenario.resolve(),
        _ => panic!("resolve_flags: `{verb}` is neither simulate nor spawn"),
    };
    Ok(scenario.map_err(|e| e.to_string()))
}

/// `|a - b| / max(1, |b|)`, the scaled difference the issue asks for.
pub fn scaled_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

/// Every row, to tick `last`, of the resolved scenario `scenario` run in this process with the
/// joins and leaves of a co-simulation's `membership.csv` (`membership`) replayed at the
/// boundaries it names: a joiner starts where the plant starts one given no `--pose` (1 m
/// behind its slot), with its generated friction, and runs the built-in law of its slot, as a
/// joiner's agent builds it (`agent --leader --separation --bearing-deg`). The reference of a
/// run with joiners, which `simulate` cannot have.
pub fn reference_rows_with_membership(
    scenario: &Scenario,
    membership: &[lockstep::log::MembershipRow],
    last: u64,
) -> Vec<TrajectoryRow> {
    use lockstep::log::MembershipEvent;
    let mut run = ReferenceRun::new(scenario);
    let mut rows = Vec::new();
    loop {
        let k = run.tick();
        for m in membership {
            match m.event {
                MembershipEvent::Left if m.tick == k + 1 => {
                    run.leave(m.robot).expect("a robot of the run leaves");
                }
                MembershipEvent::Joined if m.tick == k => {
                    let slot = m.slot.expect("a join has a slot");
                    let spec = scenario::RobotSpec::joiner(
                        m.robot,
                        slot.leader,
                        slot.separation,
                        slot.bearing.to_degrees(),
                    );
                    let controller =
                        scenario::try_build_controller(scenario, &spec).expect("the built-in law");
                    let agent = lockstep::Agent::new(m.robot, controller, scenario.link);
                    let request = lockstep::JoinRequest {
                        robot: m.robot,
                        slot,
                        friction: scenario::generated_friction(scenario.friction_seed, m.robot),
                        pose: None,
                        agent: None,
                    };
                    run.join(request, agent).expect("the join is accepted");
                }
                _ => {}
            }
        }
        run.boundary();
        let more = run.step(&mut rows).expect("controllers step");
        if !more || k >= last {
            return rows;
        }
    }
}
