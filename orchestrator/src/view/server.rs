//! The view's HTTP server: axum on a single-threaded tokio runtime, kept inside this module so
//! the rest of the orchestrator stays synchronous.
//!
//! Routes: `/` (the page), `/view.js`, `/view.css` (embedded with `include_str!`: the page works
//! offline, no CDN), `/api/meta` (the run), and for a replay `/api/frames` (every `stride`-th
//! tick) and `/api/frame?tick=N` (one tick exactly), for a live run `/api/stream` (server-sent
//! events, the newest frame at most [`super::live`]'s display rate; a slow browser skips frames)
//! and `/api/frame` (the newest frame). `/api/hold?ms=N` answers after `N` ms (at most 60 s): a
//! page opened with `?hold=N` loads an image from it, which holds back its `load` event, so
//! that a headless browser's `--dump-dom` shows the page after `N` ms of live updates.

use std::net::{SocketAddr, TcpListener};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use axum::extract::{Query, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::stream::{self, Stream};
use tokio::sync::watch;

use super::replay::Replay;

const INDEX: &str = include_str!("page/index.html");
const SCRIPT: &str = include_str!("page/view.js");
const STYLE: &str = include_str!("page/view.css");

/// What the server shows.
pub enum Source {
    /// A finished run, with its frames as JSON (made once).
    Replay {
        /// The run.
        replay: Arc<Replay>,
        /// `/api/frames`.
        frames: Arc<String>,
    },
    /// A running simulation's newest frame.
    Live(watch::Receiver<Arc<String>>),
}

struct Shared {
    meta: String,
    source: Source,
}

/// Binds `addr` (so that an address in use is an error before anything else starts).
pub fn bind(addr: SocketAddr) -> anyhow::Result<TcpListener> {
    let listener = TcpListener::bind(addr).with_context(|| {
        format!("--listen {addr}: cannot listen there (is another view or server on that port?)")
    })?;
    listener
        .set_nonblocking(true)
        .context("cannot make the view's socket non-blocking")?;
    Ok(listener)
}

/// Serves `source` on `listener` until the process ends (or `until` resolves).
pub fn serve(
    listener: TcpListener,
    meta: &super::scene::Meta,
    source: Source,
    until: impl std::future::Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let shared = Arc::new(Shared {
        meta: serde_json::to_string(meta)?,
        source,
    });
    let app = Router::new()
        .route("/", get(|| async { Html(INDEX) }))
        .route(
            "/view.js",
            get(|| async { asset("text/javascript", SCRIPT) }),
        )
        .route("/view.css", get(|| async { asset("text/css", STYLE) }))
        .route("/api/meta", get(meta_json))
        .route("/api/frames", get(frames))
        .route("/api/frame", get(frame))
        .route("/api/stream", get(stream_frames))
        .route("/api/hold", get(hold))
        .with_state(shared);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the view's runtime")?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)
            .context("cannot hand the view's socket to tokio")?;
        axum::serve(listener, app)
            .with_graceful_shutdown(until)
            .await
            .context("the view's server failed")
    })
}

fn asset(kind: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

fn json(body: String) -> Response {
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

async fn meta_json(State(s): State<Arc<Shared>>) -> Response {
    json(s.meta.clone())
}

async fn frames(State(s): State<Arc<Shared>>) -> Response {
    match &s.source {
        Source::Replay { frames, .. } => json(frames.as_ref().clone()),
        Source::Live(_) => {
            (StatusCode::NOT_FOUND, "a live view has no frames to replay").into_response()
        }
    }
}

#[derive(serde::Deserialize)]
struct TickQuery {
    tick: Option<u64>,
}

async fn frame(State(s): State<Arc<Shared>>, Query(q): Query<TickQuery>) -> Response {
    match &s.source {
        Source::Replay { replay, .. } => {
            let tick = q.tick.unwrap_or(replay.meta.first_tick);
            let replay = replay.clone();
            // Stepping the reference to a late tick takes a moment: off the runtime's thread.
            let frame = tokio::task::spawn_blocking(move || replay.frame_at(tick)).await;
            match frame {
                Ok(Some(f)) => json(serde_json::to_string(&f).unwrap_or_default()),
                _ => (
                    StatusCode::NOT_FOUND,
                    format!("tick {tick} is not in the log"),
                )
                    .into_response(),
            }
        }
        Source::Live(rx) => json(rx.borrow().as_ref().clone()),
    }
}

async fn stream_frames(State(s): State<Arc<Shared>>) -> Response {
    match &s.source {
        Source::Live(rx) => Sse::new(frame_events(rx.clone()))
            .keep_alive(KeepAlive::default())
            .into_response(),
        Source::Replay { .. } => {
            (StatusCode::NOT_FOUND, "a replay has no live stream").into_response()
        }
    }
}

/// The newest frame, then each newer one: `watch` keeps only the newest, so a browser that
/// reads slowly gets fewer frames, never a backlog.
fn frame_events(
    mut rx: watch::Receiver<Arc<String>>,
) -> impl Stream<Item = Result<Event, std::convert::Infallible>> {
    rx.mark_changed();
    stream::unfold(rx, |mut rx| async move {
        rx.changed().await.ok()?;
        let data = rx.borrow_and_update().clone();
        Some((Ok(Event::default().data(data.as_str())), rx))
    })
}

#[derive(serde::Deserialize)]
struct HoldQuery {
    ms: Option<u64>,
}

/// A 1x1 transparent GIF.
const PIXEL: &[u8] = b"GIF89a\x01\x00\x01\x00\x80\x00\x00\x00\x00\x00\x00\x00\x00!\xf9\x04\x01\x00\x00\x00\x00,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02D\x01\x00;";

async fn hold(Query(q): Query<HoldQuery>) -> Response {
    let ms = q.ms.unwrap_or(0).min(60_000);
    tokio::time::sleep(Duration::from_millis(ms)).await;
    (
        [
            (header::CONTENT_TYPE, "image/gif"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        PIXEL,
    )
        .into_response()
}
