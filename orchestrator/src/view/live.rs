//! The live observer of `orchestrator view --sim NAME`: a read-only subscriber of the plant's
//! measurement frames, on a thread of its own.
//!
//! Why it cannot slow or stall the lockstep:
//! - it opens one service, the measurements, with one subscriber and no publisher: the plant
//!   waits for commands only, never for a subscriber, and nothing it sends can reach the plant;
//! - the measurement service has safe overflow and a queue of 2 frames per subscriber
//!   (`bus_types::services::Qos::MEASUREMENTS`): when the observer falls behind, the plant's
//!   send overwrites the oldest frame in the observer's queue instead of waiting, so the plant
//!   never blocks on it, and a killed observer leaves a queue nobody reads;
//! - it polls every [`POLL`], keeps only the newest frame (decimation to the display rate) and
//!   copies it out at once (it never holds a loaned sample);
//! - the browser side is a `tokio::sync::watch` channel holding the newest frame: a slow or
//!   gone browser skips frames, it cannot queue them up or push back on this thread;
//! - the service is sized for [`bus_types::services::MAX_VIEWERS`] observers beyond every
//!   process a run needs, so viewers take no robot's or tool's place.
//!
//! - when the run is over (the plant's last frame, or no plant for a second) it lets go of the
//!   bus at once, so the simulation's services go with its orchestrator and the name is free for
//!   the next `spawn`, which it then shows too.
//!
//! Slots come from the run's directory (`--out`): `scenario.toml` once, `membership.csv` as it
//! grows (the plant writes each join, removal and reassignment at its tick boundary).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use bus_types::services::{Access, MAX_VIEWERS};
use bus_types::{Bus, BusError, FrameHeader, RobotMeasurement, ServiceNames};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::PortFactory as _;
use lockstep::log::parse_membership;
use scenario::Scenario;
use tokio::sync::watch;

use super::scene::{robots, Meta, ReferenceTrack, Sensed, Slots, Snapshot};

/// How often the observer looks for a new frame.
const POLL: Duration = Duration::from_millis(10);

/// Most frames a second sent to the browsers.
const DISPLAY_RATE: f64 = 30.0;

/// How often `membership.csv` is looked at.
const MEMBERSHIP_POLL: Duration = Duration::from_millis(100);

/// A running observer: the newest frame as JSON, for the server.
pub struct Live {
    /// What the page is told first.
    pub meta: Meta,
    /// The newest frame, as JSON (`null` before the first).
    pub frames: watch::Receiver<Arc<String>>,
}

/// Opens simulation `sim`'s measurements and starts the observer thread; it runs until the
/// process ends. `out` is the run's directory, for the slots (without it, or without its
/// `scenario.toml`, the view shows no slots and no errors).
pub fn start(sim: &str, out: Option<&Path>) -> anyhow::Result<Live> {
    let scenario = match out.map(|d| d.join("scenario.toml")) {
        Some(p) if p.exists() => {
            Some(Scenario::load(&p.display().to_string()).map_err(crate::setup::BadInput)?)
        }
        Some(p) => {
            eprintln!(
                "view: {} not found: the view shows no slots and no errors (give the run's --out)",
                p.display()
            );
            None
        }
        None => None,
    };
    let meta = Meta {
        mode: "live",
        name: scenario
            .as_ref()
            .map_or_else(|| sim.to_string(), |s| s.name.clone()),
        step: scenario.as_ref().map_or(0.001, |s| s.step),
        front_offset: scenario
            .as_ref()
            .map_or(0.25, |s| s.plant.body.front_offset),
        first_tick: 0,
        last_tick: 0,
        stride: 1,
        reference: Vec::new(),
        sim: Some(sim.to_string()),
        palette: crate::palette::palette_hex(),
    };
    let (tx, rx) = watch::channel(Arc::new("null".to_string()));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<anyhow::Result<()>>();
    let sim = sim.to_string();
    let membership = out.map(|d| d.join("membership.csv"));
    // iceoryx2's ports stay on the thread that made them.
    std::thread::Builder::new()
        .name("view-observer".into())
        .spawn(move || {
            let names = ServiceNames::new(&sim);
            let port = match open(&names, &sim) {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            observe(port, names, scenario, membership, tx);
        })?;
    ready_rx
        .recv()
        .map_err(|_| anyhow!("the view's observer thread ended before it started"))??;
    Ok(Live { meta, frames: rx })
}

/// The observer's node, the measurement service and its subscriber, held together: dropping
/// them leaves nothing of the observer on the simulation's bus.
struct Port {
    sub: iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        [RobotMeasurement],
        FrameHeader,
    >,
    service: bus_types::services::FrameService,
    _bus: Bus,
}

/// The observer's node and subscriber.
fn open(names: &ServiceNames, sim: &str) -> anyhow::Result<Port> {
    let bus = Bus::new(names.clone(), &names.view_node(std::process::id()))?;
    let service = bus.measurements(Access::Open).map_err(|e| match e {
        BusError::DoesNotExist(_) => anyhow!(
            "no simulation named `{sim}` is running (start one with `orchestrator spawn --sim {sim}`)"
        ),
        BusError::Full(_) => full(sim),
        e => e.into(),
    })?;
    let sub = service.subscriber_builder().create().map_err(|e| match e {
        SubscriberCreateError::ExceedsMaxSupportedSubscribers => full(sim),
        e => anyhow!("cannot subscribe to the measurements of `{sim}`: {e:?}"),
    })?;
    Ok(Port {
        sub,
        service,
        _bus: bus,
    })
}

fn full(sim: &str) -> anyhow::Error {
    anyhow!(
        "simulation `{sim}` has as many viewers as it admits ({MAX_VIEWERS} beyond its own processes): close one first"
    )
}

/// How long the measurements may have no publisher (a plant killed) before the observer takes
/// the run for over.
const NO_PLANT: Duration = Duration::from_secs(1);

/// How often an observer whose run is over looks for a new run of the same name.
const REOPEN: Duration = Duration::from_millis(500);

/// The observer's loop: newest frame in, JSON out at the display rate. When the run is over
/// (the plant's last frame, or no plant for [`NO_PLANT`]), it lets go of the bus at once, so
/// that the simulation's services go with its orchestrator and the name is free for the next
/// `spawn`; then it watches for a new run of the same name.
fn observe(
    port: Port,
    names: ServiceNames,
    scenario: Option<Scenario>,
    membership: Option<PathBuf>,
    tx: watch::Sender<Arc<String>>,
) {
    let mut port = Some(port);
    let mut reopen_at = Instant::now();
    let mut plant_seen = Instant::now();
    let mut slots = Slots::new(scenario.as_ref(), Vec::new());
    let mut track = scenario.as_ref().map(ReferenceTrack::new);
    let mut rate: VecDeque<(Instant, u64)> = VecDeque::new();
    let mut members_len = None;
    let mut members_at = Instant::now() - MEMBERSHIP_POLL;
    let mut sent_at = Instant::now() - Duration::from_secs(1);
    let mut sent_tick = None;
    let mut ended = false;
    // The newest frame's header, and its entries (the buffer is kept from frame to frame).
    let mut newest: Option<FrameHeader> = None;
    let mut entries: Vec<RobotMeasurement> = Vec::new();
    let h = scenario.as_ref().map_or(0.001, |s| s.step);
    loop {
        if port.is_none() && reopen_at.elapsed() >= REOPEN {
            reopen_at = Instant::now();
            if let Ok(p) = open(&names, names.sim()) {
                port = Some(p);
                plant_seen = Instant::now();
                (ended, newest, sent_tick) = (false, None, None);
                rate.clear();
                track = scenario.as_ref().map(ReferenceTrack::new);
                members_len = None;
            }
        }
        if let Some(p) = &port {
            // Copy every waiting frame out at once, keep the newest: at most the queue's 2.
            while let Ok(Some(s)) = p.sub.receive() {
                let f = *s.user_header();
                if f.flags & FRAME_STOP != 0 {
                    ended = true;
                } else {
                    entries.clear();
                    entries.extend_from_slice(s.payload());
                    let now = Instant::now();
                    rate.push_back((now, f.tick));
                    while rate.len() > 2 && now - rate[0].0 > Duration::from_secs(1) {
                        rate.pop_front();
                    }
                    newest = Some(f);
                }
            }
            if p.service.dynamic_config().number_of_publishers() > 0 {
                plant_seen = Instant::now();
            } else if plant_seen.elapsed() > NO_PLANT {
                ended = true;
            }
            if ended {
                port = None;
                reopen_at = Instant::now();
            }
        }
        if let Some(path) = &membership {
            if members_at.elapsed() >= MEMBERSHIP_POLL {
                members_at = Instant::now();
                let len = std::fs::metadata(path).map(|m| m.len()).ok();
                if len != members_len {
                    // A row being written is cut: read again at the next poll.
                    if let Some(rows) = std::fs::read_to_string(path)
                        .ok()
                        .and_then(|t| parse_membership(&t).ok())
                    {
                        slots.set_rows(rows);
                        members_len = len;
                        sent_tick = None;
                    }
                }
            }
        }
        let due = sent_at.elapsed().as_secs_f64() >= 1.0 / DISPLAY_RATE;
        if let Some(f) = &newest {
            if due && (sent_tick != Some(f.tick) || ended) {
                let tps = match (rate.front(), rate.back()) {
                    (Some(a), Some(b)) if b.0 > a.0 => {
                        Some((b.1 - a.1) as f64 / (b.0 - a.0).as_secs_f64())
                    }
                    _ => None,
                };
                let frame = frame_of(f, &entries, &slots, track.as_mut(), tps, h, ended);
                if let Ok(json) = serde_json::to_string(&frame) {
                    tx.send_replace(Arc::new(json));
                }
                sent_at = Instant::now();
                sent_tick = Some(f.tick);
                if ended {
                    newest = None;
                }
            }
        }
        std::thread::sleep(POLL);
    }
}

/// The page's frame of one measurement frame.
fn frame_of(
    f: &FrameHeader,
    entries: &[RobotMeasurement],
    slots: &Slots,
    track: Option<&mut ReferenceTrack>,
    tps: Option<f64>,
    h: f64,
    ended: bool,
) -> Snapshot {
    let sensed: Vec<Sensed> = entries
        .iter()
        .enumerate()
        .filter(|(_, m)| m.active == 1)
        .map(|(id, m)| Sensed {
            id: id as u32,
            pose: [m.x_m, m.y_m, m.theta_rad],
            leader: (m.leader != NO_ROBOT).then_some(m.leader),
            errors: None,
            sensing: (m.has_leader == 1).then_some((m.separation_m, m.bearing_rad)),
        })
        .collect();
    Snapshot {
        tick: f.tick,
        t: f.t_s,
        reference: track.and_then(|t| t.at(f.tick)),
        robots: robots(f.tick, &sensed, slots),
        tps,
        realtime: tps.map(|r| r * h),
        ended,
    }
}
