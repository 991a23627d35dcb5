use std::process::ExitCode;

use bus_types::codes::OrchestratorExit;
use clap::Parser as _;
use orchestrator::cli::{Cli, Command};
use orchestrator::command;
use orchestrator::setup::BadInput;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            eprintln!("error: {err:#}");
            let code = if err.downcast_ref::<BadInput>().is_some() {
                OrchestratorExit::BadInput
            } else {
                OrchestratorExit::RunFailed
            };
            ExitCode::from(code)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<OrchestratorExit> {
    match cli.command {
        Command::Simulate(args) => {
            plant::parallel::use_threads(args.threads.into()).map_err(anyhow::Error::msg)?;
            let outcome = command::simulate::run(&args.config()?)?;
            print!("{}", outcome.summary.table());
            if args.plot {
                orchestrator::plot::plot_dir(&args.out)?;
                println!("figures in {}", args.out.join("plots").display());
            }
            if let Some(f) = &outcome.fault {
                eprintln!(
                    "error: {f}; {}",
                    orchestrator::repair::keep_whole_ticks(&args.out)
                );
                return Ok(OrchestratorExit::RunFailed);
            }
            if outcome.interrupted {
                eprintln!(
                    "interrupted after tick {}; {}",
                    outcome.summary.ticks.saturating_sub(1),
                    orchestrator::repair::keep_whole_ticks(&args.out)
                );
                return Ok(OrchestratorExit::Interrupted);
            }
            println!("wrote {}", args.out.display());
            Ok(OrchestratorExit::Ok)
        }
        Command::AddFollower(args) => tool_result(command::tool::add_follower(&args)?),
        Command::Remove(args) => tool_result(command::tool::remove(&args)?),
        Command::Plot(args) => {
            let files = orchestrator::plot::plot_dir(&args.dir)?;
            println!(
                "wrote {} into {}",
                bus_types::text::count(files.len(), "figure"),
                args.dir.join("plots").display()
            );
            Ok(OrchestratorExit::Ok)
        }
        Command::Sweep(args) => orchestrator::sweep::run(&args),
        Command::SweepRun(args) => orchestrator::sweep::run_one(&args),
        Command::View(args) => orchestrator::view::run(&args),
        Command::Report(args) => match command::report::run(&args)? {
            Some(path) => {
                println!("wrote {}", path.display());
                Ok(OrchestratorExit::Ok)
            }
            None => {
                eprintln!(
                    "interrupted; {} was not written",
                    args.out.join("report.md").display()
                );
                Ok(OrchestratorExit::Interrupted)
            }
        },
        Command::StringStability(args) => {
            let path = command::string_stability::run(&args)?;
            println!("wrote {}", path.display());
            Ok(OrchestratorExit::Ok)
        }
        Command::Bench(args) => {
            let file = orchestrator::bench::run(&args)?;
            print!("{}", orchestrator::bench::table(&file));
            if let Some(p) = &args.json {
                println!("wrote {}", p.display());
            }
            Ok(OrchestratorExit::Ok)
        }
        Command::BenchUdsAgent(args) => {
            orchestrator::bench::uds::agent(&args)?;
            Ok(OrchestratorExit::Ok)
        }
        Command::BenchBareAgent(args) => {
            orchestrator::bench::bare::agent(&args)?;
            Ok(OrchestratorExit::Ok)
        }
        Command::Spawn(args) => {
            let outcome = command::spawn::run(&args.config()?)?;
            if let Some(s) = &outcome.summary {
                print!("{}", s.table());
                if args.plot {
                    orchestrator::plot::plot_dir(&args.out)?;
                    println!("figures in {}", args.out.join("plots").display());
                }
            }
            if outcome.code == OrchestratorExit::Ok {
                println!("{}", outcome.message);
            } else {
                eprintln!("{}", outcome.message);
            }
            Ok(outcome.code)
        }
    }
}

fn tool_result((code, message): (OrchestratorExit, String)) -> anyhow::Result<OrchestratorExit> {
    if code == OrchestratorExit::Ok {
        println!("{message}");
    } else {
        eprintln!("{message}");
    }
    Ok(code)
}
