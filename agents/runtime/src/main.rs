//! The `agent` process of the built-in laws (`scenario::laws`): one robot's controller.
//!
//! Normally started by `orchestrator spawn`; to start one by hand (say, under a debugger), run an
//! orchestrator with `--external ID` and use the command line it prints. `agent --help` lists
//! the arguments; a law of your own runs the same way with the SDK (`agent_runtime::run`).

fn main() -> std::process::ExitCode {
    agent_runtime::try_run(|robot| scenario::try_build_controller(robot.scenario, robot.spec))
}
