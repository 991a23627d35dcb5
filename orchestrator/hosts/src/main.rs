//! `formation-host`: robots' agents on other hosts over zenoh (see the crate docs and
//! docs/hosts.md).

use std::process::ExitCode;

use bus_types::codes::BridgeExit;
use clap::Parser as _;
use formation_hosts::{bridge, serve};

/// Runs some robots' agents of a formation co-simulation on another host, over zenoh.
///
/// On the plant's host, once: `formation-host pair --host B` (copy the host's half to B). On the
/// host with the agents: `formation-host serve --name B`. On the plant's host the orchestrator
/// starts `formation-host bridge` itself (`spawn --remote ID@B`).
///
/// Exit codes of `bridge`: 0 the run ended, 1 failure, 2 bad input, 3 the host's daemon went
/// away, 4 the host refused the simulation, 5 no daemon answered. `serve`: 0 stopped by
/// SIGINT/SIGTERM, 1 failure, 2 bad input.
#[derive(Debug, clap::Parser)]
#[command(name = "formation-host", version)]
struct Cli {
    #[command(subcommand)]
    command: Verb,
}

#[derive(Debug, clap::Subcommand)]
enum Verb {
    /// Pairs this machine's orchestrator with a host: writes the two certificates of a new
    /// pairing (docs/hosts.md, "Pairing two hosts") and says what to copy to the host.
    Pair(formation_hosts::pairing::PairArgs),
    /// The daemon of a host that runs robots' agents: waits for simulations from the
    /// orchestrator it is paired with, runs their agents there (only the programs it declares),
    /// relays their bytes.
    Serve(serve::ServeArgs),
    /// The plant's host's end of the link to one host (started by `orchestrator spawn`).
    Bridge(bridge::BridgeArgs),
    /// Times zenoh round trips through a `pong` (BENCHMARKS.md).
    #[command(hide = true)]
    Ping(formation_hosts::ping::PingArgs),
    /// Echoes `ping`'s samples.
    #[command(hide = true)]
    Pong(formation_hosts::ping::PingArgs),
}

fn main() -> ExitCode {
    // zenoh's own log (a refused TLS handshake, a closed link) when RUST_LOG asks for it.
    if std::env::var_os("RUST_LOG").is_some() {
        zenoh::init_log_from_env_or("error");
    }
    let cli = Cli::parse();
    match cli.command {
        Verb::Pair(args) => report(formation_hosts::pairing::pair(&args)),
        Verb::Serve(args) => report(serve::run(&args)),
        Verb::Ping(args) => report(formation_hosts::ping::ping(&args)),
        Verb::Pong(args) => report(formation_hosts::ping::pong(&args)),
        Verb::Bridge(args) => {
            let code: BridgeExit = bridge::run(&args);
            ExitCode::from(code as u8)
        }
    }
}

fn report(r: anyhow::Result<()>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("formation-host: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
