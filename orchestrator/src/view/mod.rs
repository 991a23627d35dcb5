//! `orchestrator view`: the formation in a browser, replayed from a finished run's directory or
//! live from a running simulation.
//!
//! - [`replay`] reads a run's logs once (through the logs' one reader) and serves them as
//!   frames; the page plays, pauses, seeks and changes speed by itself.
//! - [`live`] is a read-only observer of the plant's measurement frames, on a thread of its
//!   own; its module doc says why it cannot slow or stall the lockstep.
//! - [`scene`] is what the page draws (robots, links, slots, errors, the reference), as JSON.
//! - [`server`] is the HTTP side: axum with server-sent events on a single-threaded tokio
//!   runtime, the only async code of the workspace, kept in this module. axum because it is
//!   the well-kept server with SSE built in; SSE rather than websockets because the data goes
//!   one way and a browser reconnects by itself.
//! - [`browser`] drives a headless Chromium for `--screenshot`.
//!
//! The page (`page/`: HTML, plain JS drawing the formation on a canvas and the error charts in
//! SVG, CSS) is embedded in the binary with `include_str!`: it needs no network.

pub mod browser;
pub mod live;
pub mod replay;
pub mod scene;
pub mod server;

use std::io::Write as _;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use bus_types::codes::OrchestratorExit;

use crate::setup::BadInput;

/// Flags of `view`.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// A finished run's directory (of `simulate` or `spawn`): replay its trajectory.csv, with
    /// scenario.toml, membership.csv and link.csv if there.
    #[arg(value_name = "DIR", conflicts_with = "sim")]
    pub dir: Option<PathBuf>,
    /// Show the running simulation of this name live (a read-only observer of its plant).
    #[arg(long, value_name = "NAME", value_parser = bus_types::names::check_sim_name)]
    pub sim: Option<String>,
    /// With --sim: the run's output directory (`spawn --out`), for its scenario.toml and
    /// membership.csv (the followers' slots).
    #[arg(long, value_name = "DIR", default_value = "out", requires = "sim")]
    pub out: PathBuf,
    /// Address to serve the page on (port 0: any free port; the URL is printed). Loopback
    /// only unless you give another address.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:0")]
    pub listen: SocketAddr,
    /// Render the page in headless Chromium, write this PNG and exit.
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
    /// With --screenshot: the tick shown, paused (replay) [default: the last].
    #[arg(long, value_name = "TICK", requires = "screenshot")]
    pub at: Option<u64>,
    /// With --screenshot: the browser window, WIDTHxHEIGHT pixels.
    #[arg(long, value_name = "WxH", default_value = "1280x800", value_parser = browser::parse_window)]
    pub window: (u32, u32),
}

/// Runs `view`: serves until Ctrl-C (exit 130), or writes the screenshot (exit 0).
pub fn run(args: &ViewArgs) -> anyhow::Result<OrchestratorExit> {
    // Counting from before the URL is printed: a Ctrl-C once it is shown is never missed.
    let interrupts = crate::interrupt::Interrupts::start();
    let (meta, source) = match (&args.dir, &args.sim) {
        (Some(dir), None) => {
            let replay = replay::Replay::read(dir)?;
            let frames = serde_json::to_string(&replay.frames())?;
            (
                replay.meta.clone(),
                server::Source::Replay {
                    replay: Arc::new(replay),
                    frames: Arc::new(frames),
                },
            )
        }
        (None, Some(sim)) => {
            let live = live::start(sim, Some(&args.out))?;
            (live.meta, server::Source::Live(live.frames))
        }
        _ => return Err(BadInput::flag(
            "view: give a run's directory (`view DIR`) or a running simulation (`view --sim NAME`)"
                .into(),
        )
        .into()),
    };
    let listener = server::bind(args.listen)?;
    let addr = listener
        .local_addr()
        .context("the view's socket has no address")?;
    let url = format!("http://{addr}/");
    if let Some(png) = &args.screenshot {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let server = std::thread::spawn(move || {
            server::serve(listener, &meta, source, async {
                let _ = stop_rx.await;
            })
        });
        let page = match (&args.dir, args.at) {
            (Some(_), Some(tick)) => format!("{url}?tick={tick}&paused=1&hold=1500"),
            (Some(_), None) => format!("{url}?tick=last&paused=1&hold=1500"),
            (None, _) => format!("{url}?hold=2500"),
        };
        let shot = browser::Chromium::find()
            .and_then(|c| c.screenshot(&page, png, args.window, Duration::from_secs(30)));
        let _ = stop_tx.send(());
        let served = server.join();
        shot?;
        match served {
            Ok(r) => r?,
            Err(_) => anyhow::bail!("the view's server panicked"),
        }
        println!("wrote {}", png.display());
        return Ok(OrchestratorExit::Ok);
    }
    println!("view: {url}");
    let _ = std::io::stdout().flush();
    server::serve(listener, &meta, source, async move {
        while interrupts.count() == 0 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })?;
    Ok(OrchestratorExit::Interrupted)
}
