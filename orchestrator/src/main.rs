use std::process::ExitCode;

use clap::Parser as _;
use orchestrator::cli::{Cli, Command};
use orchestrator::command;
use orchestrator::exit_codes;
use orchestrator::setup::BadInput;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(err) => {
            eprintln!("error: {err:#}");
            let code = if err.downcast_ref::<BadInput>().is_some() {
                exit_codes::BAD_INPUT
            } else {
                exit_codes::RUN_FAILED
            };
            ExitCode::from(code)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<u8> {
    match cli.command {
        Command::Simulate(args) => {
            let outcome = command::simulate::run(&args)?;
            print!("{}", outcome.summary.table());
            if args.plot {
                orchestrator::plot::plot_dir(&args.out)?;
                println!("figures in {}", args.out.join("plots").display());
            }
            if let Some(f) = &outcome.fault {
                eprintln!(
                    "error: {f}; log kept in {} ({})",
                    args.out.join("trajectory.csv").display(),
                    outcome.summary.logged()
                );
                return Ok(exit_codes::RUN_FAILED);
            }
            if outcome.interrupted {
                eprintln!(
                    "interrupted after tick {}; log kept in {} ({})",
                    outcome.summary.ticks.saturating_sub(1),
                    args.out.join("trajectory.csv").display(),
                    outcome.summary.logged()
                );
                return Ok(exit_codes::INTERRUPTED);
            }
            println!("wrote {}", args.out.display());
            Ok(exit_codes::OK)
        }
        Command::AddFollower(args) => tool_result(command::tool::add_follower(&args)?),
        Command::Remove(args) => tool_result(command::tool::remove(&args)?),
        Command::Plot(args) => {
            let files = orchestrator::plot::plot_dir(&args.dir)?;
            println!(
                "wrote {} figures into {}",
                files.len(),
                args.dir.join("plots").display()
            );
            Ok(exit_codes::OK)
        }
        Command::Report(args) => match command::report::run(&args)? {
            Some(path) => {
                println!("wrote {}", path.display());
                Ok(exit_codes::OK)
            }
            None => {
                eprintln!(
                    "interrupted; {} was not written",
                    args.out.join("report.md").display()
                );
                Ok(exit_codes::INTERRUPTED)
            }
        },
        Command::StringStability(args) => {
            let path = command::string_stability::run(&args)?;
            println!("wrote {}", path.display());
            Ok(exit_codes::OK)
        }
        Command::Bench(args) => {
            let file = orchestrator::bench::run(&args)?;
            print!("{}", orchestrator::bench::table(&file));
            if let Some(p) = &args.json {
                println!("wrote {}", p.display());
            }
            Ok(exit_codes::OK)
        }
        Command::BenchUdsAgent(args) => {
            orchestrator::bench::uds::agent(&args)?;
            Ok(exit_codes::OK)
        }
        Command::BenchBareAgent(args) => {
            orchestrator::bench::bare::agent(&args)?;
            Ok(exit_codes::OK)
        }
        Command::Spawn(args) => {
            let outcome = command::spawn::run(&args)?;
            if let Some(s) = &outcome.summary {
                print!("{}", s.table());
                if args.plot {
                    orchestrator::plot::plot_dir(&args.out)?;
                    println!("figures in {}", args.out.join("plots").display());
                }
            }
            if outcome.code == exit_codes::OK {
                println!("{}", outcome.message);
            } else {
                eprintln!("{}", outcome.message);
            }
            Ok(outcome.code)
        }
    }
}

fn tool_result((code, message): (u8, String)) -> anyhow::Result<u8> {
    if code == exit_codes::OK {
        println!("{message}");
    } else {
        eprintln!("{message}");
    }
    Ok(code)
}
