//! The plant process's driver of the tick core ([`lockstep::TickCore`]) over iceoryx2: it
//! publishes each tick's measurements, collects the agents' commands, applies the
//! orchestrator's control messages at tick boundaries, and writes the logs. The order inside a
//! tick and the membership rules are the core's; this file only moves bytes.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::codes::{CommandKind, ControlKind, EventKind, Phase, PlantExit};
use bus_types::{
    Bus, FrameHeader, PlantControl, RobotMeasurement, ServiceNames, WaitMode, SCHEMA_VERSION,
};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::prelude::PortFactory as _;
use lockstep::log::{LogOptions, LogPaths, Logs, MembershipEvent, MembershipRow};
use lockstep::membership::DropReason;
use lockstep::summary::SummaryBuilder;
use lockstep::{Change, Hello, JoinRequest, TickCore, TickRows};
use plant::{Friction, PlantConfig, Pose, Slot};

use crate::ignored::{Controls, Reason, Rejected};
use crate::ports::Ports;
use bus_types::services::port_error;

/// How the plant runs.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Wait policy of the simulation.
    pub wait: WaitMode,
    /// Longest wait for one tick's commands.
    pub tick_timeout: Duration,
    /// Longest wait for the agents' hellos.
    pub startup_timeout: Duration,
    /// Start with a tick budget of zero (the orchestrator paces the run).
    pub paced: bool,
    /// Robots the bus holds: ids 0 to `max_robots - 1`, the entries of every frame.
    pub max_robots: u32,
}

/// What `--bench-out` asks for.
#[derive(Debug, Clone)]
pub struct BenchSettings {
    /// Where to write the report.
    pub out: std::path::PathBuf,
    /// Ticks before timing starts.
    pub warmup: u64,
}

/// Timing of a benchmarked run.
struct Bench {
    settings: BenchSettings,
    latency: hdrhistogram::Histogram<u64>,
    started: Option<(Instant, u64)>,
    pids: Vec<u32>,
}

impl Bench {
    fn cpu_now(&self) -> u64 {
        std::iter::once(std::process::id())
            .chain(self.pids.iter().copied())
            .filter_map(lockstep::bench::cpu_time_ns)
            .sum()
    }

    fn report(&self, ticks_done: u64) -> bus_types::BenchReport {
        let (wall_s, cpu_s) = match self.started {
            Some((t0, c0)) => (
                t0.elapsed().as_secs_f64(),
                self.cpu_now().saturating_sub(c0) as f64 * 1e-9,
            ),
            None => (0.0, 0.0),
        };
        let h = &self.latency;
        bus_types::BenchReport {
            warmup_ticks: self.settings.warmup,
            ticks: ticks_done.saturating_sub(self.settings.warmup),
            latency_ns: lockstep::bench::percentiles(h),
            wall_s,
            cpu_s,
        }
    }
}

/// Why the tick loop ended early.
#[derive(Debug)]
enum Halt {
    /// Stop requested.
    Stopped,
    /// `robot` did not answer in time.
    TimedOut { robot: u32 },
    /// A state or command out of bounds.
    Numerical(plant::NumericalFault),
    /// A bus or IO failure.
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for Halt {
    fn from(e: anyhow::Error) -> Self {
        Halt::Failed(e)
    }
}

impl From<bus_types::BusError> for Halt {
    fn from(e: bus_types::BusError) -> Self {
        Halt::Failed(e.into())
    }
}

impl From<plant::NumericalFault> for Halt {
    fn from(f: plant::NumericalFault) -> Self {
        Halt::Numerical(f)
    }
}

/// Reads control messages: a stop request ends the wait at once, a `RunUntil` moves the tick
/// budget at once (only the newest counts, and it is only read at a boundary), the others are
/// held for the next tick boundary (within [`crate::ignored::DEFERRED_MAX`]).
fn read_control(ports: &Ports, controls: &mut Controls, permit: &mut u64) -> Result<(), Halt> {
    while let Some(s) = ports.control_rx.receive().map_err(port_error)? {
        let c = *s.payload();
        match ControlKind::try_from(c.kind) {
            Ok(ControlKind::Stop) => return Err(Halt::Stopped),
            Ok(ControlKind::RunUntil) => *permit = c.tick,
            _ => controls.defer(c),
        }
    }
    Ok(())
}

/// Runs the simulation; returns the exit code.
#[allow(clippy::too_many_arguments)] // the logs, summary and settings of one run, as main.rs parses them
pub fn run(
    names: &ServiceNames,
    config: &PlantConfig,
    logs: &LogPaths,
    log_options: LogOptions,
    summary_out: Option<(&std::path::Path, &str)>,
    settings: Settings,
    bench: Option<BenchSettings>,
    stop: &AtomicBool,
) -> anyhow::Result<PlantExit> {
    let max = settings.max_robots;
    if let Some(r) = config.robots.iter().find(|r| r.id >= max) {
        anyhow::bail!(
            "robot id {} is above this simulation's limit: it holds robot ids 0 to {} (--max-robots {max})",
            r.id,
            max - 1
        );
    }
    let bus = Bus::new(names.clone(), &names.plant_node())?;
    let ports = Ports::open(&bus, settings.wait, max)?;
    // Every error of the logs names its file.
    let log = Logs::create(logs, log_options)?;
    let core = TickCore::new(config, max);
    ports.status(0, Phase::Starting, 0, core.ids().len());

    let mut run = Lockstep {
        ports: &ports,
        core,
        last_tick: config.last_tick,
        settings,
        stop,
        controls: Controls::default(),
        permit: if settings.paced { 0 } else { u64::MAX },
        log,
        summary: SummaryBuilder::default(),
        rows: TickRows::default(),
        pending: TickRows::default(),
        pending_done: 0,
        pending_links_done: 0,
        rejected: Rejected::default(),
        bench: bench.map(|settings| Bench {
            settings,
            latency: lockstep::bench::latency_histogram(),
            started: None,
            pids: Vec::new(),
        }),
    };
    let outcome = match run.await_hellos() {
        Ok(()) => run.run_ticks(),
        Err(halt) => Err(halt),
    };
    let tick = run.core.tick();
    let active = run.core.ids().len();
    if let Some(b) = &run.bench {
        let report = b.report(tick + u64::from(outcome.is_ok()));
        std::fs::write(
            &b.settings.out,
            serde_json::to_string_pretty(&report)? + "\n",
        )
        .with_context(|| format!("cannot write {}", b.settings.out.display()))?;
    }

    // Tell the agents, keep the log, report.
    let header = FrameHeader {
        tick,
        t_s: run.core.t(),
        flags: FRAME_STOP,
        active_robots: 0,
    };
    let stop_sent = ports.publish(header, &vec![RobotMeasurement::default(); max as usize]);
    // Rows of completed ticks still waiting to be formatted go out before the files close.
    let pending_written = run.flush_pending();
    let flushed = pending_written
        .map_err(|e| match e {
            Halt::Failed(e) => e,
            other => anyhow!("{other:?}"),
        })
        .and(run.log.finish().map_err(anyhow::Error::from));
    let (code, ph, robot) = match &outcome {
        Ok(()) => (PlantExit::Finished, Phase::Finished, 0),
        Err(Halt::Stopped) => (PlantExit::Stopped, Phase::Stopped, 0),
        Err(Halt::TimedOut { robot }) => (PlantExit::TimedOut, Phase::TimedOut, *robot),
        Err(Halt::Numerical(f)) => (PlantExit::NumericalFault, Phase::Failed, f.robot),
        Err(Halt::Failed(_)) => (PlantExit::Failed, Phase::Failed, 0),
    };
    let (code, ph) = if flushed.is_err() {
        (PlantExit::Failed, Phase::Failed)
    } else {
        (code, ph)
    };
    match &outcome {
        Err(Halt::Numerical(f)) if flushed.is_ok() => ports.fault(f, active),
        _ => ports.status(tick, ph, robot, active),
    }
    if let Err(Halt::TimedOut { robot }) = &outcome {
        eprintln!(
            "plant: robot {robot} sent no command for tick {tick} within {:?}",
            settings.tick_timeout
        );
    }
    run.rejected.report();
    run.controls.report();
    if let Err(Halt::Numerical(f)) = &outcome {
        eprintln!("plant: error: {f}");
    }
    if stop_sent.is_ok() {
        await_agents_leaving(&ports, Duration::from_secs(2), stop);
    }
    flushed?;
    // summary.json of every tick, whichever the logs keep; one cut short by a full disk is
    // removed (the orchestrator then computes it from the logs).
    if let Some((path, name)) = summary_out {
        let json = serde_json::to_string_pretty(&run.summary.finish(name))? + "\n";
        std::fs::write(path, json).map_err(|e| {
            let _ = std::fs::remove_file(path);
            anyhow!("cannot write {}: {e}", path.display())
        })?;
    }
    if let Err(Halt::Failed(e)) = outcome {
        return Err(e);
    }
    Ok(code)
}

/// What a wait for commands waits for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Awaited {
    /// Every robot of the start said hello.
    Hellos,
    /// Every robot in the run answered the current tick.
    Commands,
}

/// The tick core and the ports it is driven through.
struct Lockstep<'a> {
    ports: &'a Ports,
    core: TickCore,
    last_tick: Option<u64>,
    settings: Settings,
    stop: &'a AtomicBool,
    /// Control messages read mid-tick, applied at the next boundary.
    controls: Controls,
    permit: u64,
    log: Logs,
    /// `summary.json`, of every tick's rows.
    summary: SummaryBuilder,
    /// The rows of the tick just finished.
    rows: TickRows,
    /// The previous tick's rows, written while the next tick's commands are awaited.
    pending: TickRows,
    /// How many of `pending`'s trajectory rows (and their adaptation rows) are written.
    pending_done: usize,
    /// How many of `pending`'s link rows are written.
    pending_links_done: usize,
    /// Commands not acted on.
    rejected: Rejected,
    bench: Option<Bench>,
}

impl Lockstep<'_> {
    /// Waits until every robot of the configuration said hello (its ports exist, so it will see
    /// tick 0).
    fn await_hellos(&mut self) -> Result<(), Halt> {
        match self.await_commands(Awaited::Hellos, self.settings.startup_timeout) {
            Err(Halt::TimedOut { .. }) => {
                let absent = bus_types::text::ids(self.core.awaiting_hello());
                Err(Halt::Failed(anyhow!(
                    "no hello from robot(s) {absent} within {:?}",
                    self.settings.startup_timeout
                )))
            }
            other => {
                if let Some(b) = &mut self.bench {
                    let core = &self.core;
                    // One pid per process: a group's robots share theirs.
                    b.pids = core.ids().iter().filter_map(|id| core.owner(*id)).collect();
                    b.pids.sort_unstable();
                    b.pids.dedup();
                }
                other
            }
        }
    }

    fn run_ticks(&mut self) -> Result<(), Halt> {
        let mut entries = vec![RobotMeasurement::default(); self.settings.max_robots as usize];
        loop {
            // At the tick boundary: control, membership, signals, pacing.
            self.boundary()?;
            let k = self.core.tick();

            // 1. Every robot's measurements at t_k, of states that are sane.
            entries.fill(RobotMeasurement::default());
            let t = self.core.t();
            let measured = self.core.measure()?;
            let header = FrameHeader {
                tick: k,
                t_s: t,
                flags: 0,
                active_robots: measured.len() as u32,
            };
            for m in measured {
                entries[m.robot as usize] = m.into();
            }
            if let Some(b) = &mut self.bench {
                if k == b.settings.warmup {
                    b.started = Some((Instant::now(), b.cpu_now()));
                }
            }
            let published = Instant::now();
            self.ports.publish(header, &entries)?;

            // 2.-3. happen in the agents; wait for every robot's command of tick k.
            self.await_commands(Awaited::Commands, self.settings.tick_timeout)?;
            if let Some(b) = &mut self.bench {
                if k >= b.settings.warmup {
                    let ns = published.elapsed().as_nanos() as u64;
                    b.latency.saturating_record(ns.max(1));
                }
            }

            // What is left of the previous tick's rows goes out first; the rows of tick k are
            // formatted while the next tick's commands are awaited. 4. Integrate.
            self.flush_pending()?;
            let more = self.core.finish(&mut self.rows)?;
            self.log
                .push_warnings(&self.rows.warnings)
                .map_err(anyhow::Error::from)?;
            for row in &self.rows.trajectory {
                self.summary.push(row);
            }
            // `pending` is empty (written above): it takes the rows, and `rows` its buffers.
            std::mem::swap(&mut self.pending, &mut self.rows);
            self.rows.clear();
            if !more || self.last_tick == Some(k) {
                self.flush_pending()?;
                return Ok(());
            }
            if self.core.tick().is_multiple_of(128) {
                self.ports
                    .status(self.core.tick(), Phase::Running, 0, self.core.ids().len());
            }
        }
    }

    /// Everything that happens between two ticks, before tick `k`'s measurements.
    fn boundary(&mut self) -> Result<(), Halt> {
        read_control(self.ports, &mut self.controls, &mut self.permit)?;
        if self.stop.load(Ordering::Relaxed) {
            return Err(Halt::Stopped);
        }
        for c in self.controls.take() {
            self.apply_control(&c);
        }
        let k = self.core.tick();
        let mut changed = false;
        for change in self.core.boundary(Instant::now()) {
            let (kind, robot, leader) = match change {
                Change::Joined { robot, leader } => (EventKind::Joined, robot, leader),
                Change::Left { robot } => (EventKind::Left, robot, NO_ROBOT),
                Change::Relinked { robot, leader } => (EventKind::Relinked, robot, leader),
                Change::JoinDropped { robot, reason } => {
                    if reason != DropReason::Cancelled {
                        eprintln!("plant: dropping the join of robot {robot}: {reason}");
                    }
                    (EventKind::JoinDropped, robot, NO_ROBOT)
                }
            };
            changed |= kind != EventKind::JoinDropped;
            self.ports.event(kind, robot, k, leader);
            let event = match kind {
                EventKind::Joined => Some(MembershipEvent::Joined),
                EventKind::Left => Some(MembershipEvent::Left),
                EventKind::Relinked => Some(MembershipEvent::Relinked),
                EventKind::JoinDropped => None,
            };
            if let Some(event) = event {
                let slot = match event {
                    MembershipEvent::Left => None,
                    _ => self.core.plant().robot(robot).and_then(|r| r.slot),
                };
                self.log
                    .push_membership(&MembershipRow {
                        tick: k,
                        robot,
                        event,
                        slot,
                    })
                    .map_err(|e| Halt::Failed(e.into()))?;
            }
        }
        if changed {
            self.ports
                .status(k, Phase::Running, 0, self.core.ids().len());
        }
        if k > self.permit {
            let ports = self.ports;
            let stop = self.stop;
            let (permit, controls) = (&mut self.permit, &mut self.controls);
            ports.control_wait.wait(
                || -> Result<Option<()>, Halt> {
                    read_control(ports, controls, permit)?;
                    Ok((k <= *permit).then_some(()))
                },
                || {
                    if stop.load(Ordering::Relaxed) {
                        Err(Halt::Stopped)
                    } else {
                        Ok(())
                    }
                },
                |e| Halt::Failed(anyhow!("control listener failed: {e}")),
            )?;
        }
        Ok(())
    }

    /// Applies one control message at the boundary: pacing, or a membership request for the
    /// core.
    fn apply_control(&mut self, c: &PlantControl) {
        let refused = match ControlKind::try_from(c.kind) {
            Ok(ControlKind::AddRobot) => self.core.request_join(join_request(c), Instant::now()),
            Ok(ControlKind::RemoveRobot) => self
                .core
                .request_leave(c.robot, c.reassign != 0)
                .map(|_| ()),
            // Applied as they are read (see `read_control`).
            Ok(ControlKind::RunUntil | ControlKind::Stop) => Ok(()),
            Err(unknown) => {
                self.controls
                    .not_applied(|| format!("ignoring a control message: {unknown}"));
                Ok(())
            }
        };
        if let Err(why) = refused {
            self.controls.not_applied(|| why.to_string());
        }
    }

    /// Writes every pending row (a large tick's on rayon's pool, plant::parallel).
    fn flush_pending(&mut self) -> Result<(), Halt> {
        self.log
            .push_rows(self.pending.slice_from(self.pending_done))
            .map_err(anyhow::Error::from)?;
        self.pending.clear();
        self.pending_done = 0;
        self.pending_links_done = 0;
        Ok(())
    }

    /// Receives commands until `awaited` holds: hellos go to the core's membership, voltages to
    /// the current tick; the rest is refused and noted. Waits at most `timeout`, formatting a
    /// pending log row between polls.
    fn await_commands(&mut self, awaited: Awaited, timeout: Duration) -> Result<(), Halt> {
        let ports = self.ports;
        let stop = self.stop;
        let (core, controls, rejected) = (&mut self.core, &mut self.controls, &mut self.rejected);
        let permit = &mut self.permit;
        let (pending, log) = (&self.pending, &mut self.log);
        let (done, links_done) = (&mut self.pending_done, &mut self.pending_links_done);
        let max_robots = self.settings.max_robots as usize;
        let started = Instant::now();
        let waited = ports.command_wait.wait(
            || -> Result<Option<()>, Halt> {
                let is_done = |core: &TickCore| match awaited {
                    Awaited::Hellos => core.awaiting_hello().is_empty(),
                    Awaited::Commands => core.missing() == 0,
                };
                // Done as soon as it is, not when the queue is empty: a stray that publishes as
                // fast as the plant reads must not hold the tick.
                while !is_done(core) {
                    let Some(s) = ports.command_rx.receive().map_err(port_error)? else {
                        break;
                    };
                    // An agent's sample holds one command per robot it runs; a slice longer
                    // than the run has robots is cut there (no process runs more).
                    for &c in s.payload().iter().take(max_robots) {
                        if c.schema != SCHEMA_VERSION {
                            rejected.note(&c, Reason::Schema, || {
                                format!(
                                    "it speaks bus schema v{}, the plant v{SCHEMA_VERSION} (rebuild every binary together)",
                                    c.schema
                                )
                            });
                            continue;
                        }
                        match CommandKind::try_from(c.kind) {
                            Ok(CommandKind::Voltages) => {
                                if let Err(why) = core.accept(lockstep::Command::from(&c), c.pid) {
                                    rejected.note(&c, Reason::from(&why), || why.to_string());
                                }
                            }
                            Ok(CommandKind::Hello) if c.robot as usize >= max_robots => {
                                rejected.note(&c, Reason::IdTooLarge, || {
                                    format!(
                                        "robot id {} is above this simulation's limit of {max_robots} robots (--max-robots)",
                                        c.robot
                                    )
                                });
                            }
                            // The stray is told by the frame (its slot names the owner's pid).
                            Ok(CommandKind::Hello) => match core.hello(c.robot, c.pid) {
                                Hello::Refused { owner } => {
                                    rejected.note(&c, Reason::HelloRefused, || {
                                        format!(
                                            "a hello for robot {}, which pid {owner} answers for: refused, a second agent for one robot is a stray",
                                            c.robot
                                        )
                                    })
                                }
                                Hello::News | Hello::Repeat | Hello::OutOfRange => {}
                            },
                            Err(unknown) => {
                                rejected.note(&c, Reason::UnknownKind, || unknown.to_string())
                            }
                        }
                    }
                }
                let done_waiting = is_done(core);
                if !done_waiting {
                    // Use the wait: format one row of the previous tick.
                    if let (Some(row), Some(nn)) =
                        (pending.trajectory.get(*done), pending.adaptation.get(*done))
                    {
                        // Its link row, if it has one: the next, as TickRows::iter matches.
                        let link = pending
                            .link
                            .get(*links_done)
                            .filter(|l| l.tick == row.tick && l.robot == row.robot);
                        log.push(row, nn, link).map_err(anyhow::Error::from)?;
                        *done += 1;
                        *links_done += usize::from(link.is_some());
                    }
                }
                Ok(done_waiting.then_some(()))
            },
            || {
                if stop.load(Ordering::Relaxed) {
                    return Err(Halt::Stopped);
                }
                read_control(ports, controls, permit)?;
                if started.elapsed() > timeout {
                    return Err(Halt::TimedOut { robot: NO_ROBOT });
                }
                Ok(())
            },
            |e| Halt::Failed(anyhow!("command listener failed: {e}")),
        );
        match waited {
            Err(Halt::TimedOut { .. }) => Err(Halt::TimedOut {
                robot: self.core.first_missing().unwrap_or(NO_ROBOT),
            }),
            other => other,
        }
    }
}

/// The join an ADD_ROBOT control message asks for.
fn join_request(c: &PlantControl) -> JoinRequest {
    JoinRequest {
        robot: c.robot,
        slot: Slot {
            leader: c.leader,
            separation: c.separation_m,
            bearing: c.bearing_rad,
        },
        friction: Friction {
            mu1: c.friction[0],
            mu2: c.friction[1],
            mu3: c.friction[2],
            mu4: c.friction[3],
        },
        pose: (c.has_pose != 0).then_some(Pose {
            x: c.pose[0],
            y: c.pose[1],
            theta: c.pose[2],
        }),
        agent: (c.pid != 0).then_some(c.pid),
    }
}

/// After the stop frame: give the agents time to read it and close their ports; a signal that
/// arrives meanwhile (Ctrl-C, SIGTERM) ends the wait at once.
fn await_agents_leaving(ports: &Ports, grace: Duration, stop: &AtomicBool) {
    let started = Instant::now();
    let signalled = stop.load(Ordering::Relaxed);
    while ports.commands.dynamic_config().number_of_publishers() > 0
        && started.elapsed() < grace
        && (signalled || !stop.load(Ordering::Relaxed))
    {
        std::thread::sleep(Duration::from_millis(2));
    }
}
