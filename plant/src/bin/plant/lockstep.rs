//! The plant's side of the lockstep (SPEC section 7): steps 1 and 4 here, steps 2 and 3 in the
//! agents, the bus in between.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::messages::{command_kind, control_kind, phase, FRAME_STOP};
use bus_types::services::{Access, Event, PubSub};
use bus_types::wait::Waiter;
use bus_types::{
    Bus, Command, MeasurementFrame, PlantControl, PlantStatus, RobotMeasurement, ServiceNames,
    WaitMode, MAX_ROBOTS, SCHEMA_VERSION,
};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, PortFactory as _};
use nalgebra::Vector2;
use plant::log::TrajectoryWriter;
use plant::{Measurement, PlantConfig};

/// Exit codes of the plant process.
pub mod exit {
    /// Every tick done.
    pub const FINISHED: u8 = 0;
    /// A failure (see stderr).
    pub const FAILED: u8 = 1;
    /// Stopped on request (orchestrator, SIGINT or SIGTERM).
    pub const STOPPED: u8 = 3;
    /// A robot sent no command within the tick timeout.
    pub const TIMED_OUT: u8 = 4;
}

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
}

/// Why the tick loop ended early.
#[derive(Debug)]
enum Halt {
    /// Stop requested.
    Stopped,
    /// `robot` did not answer tick `tick` in time.
    TimedOut { robot: u32 },
    /// A bus or IO failure.
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for Halt {
    fn from(e: anyhow::Error) -> Self {
        Halt::Failed(e)
    }
}

struct Ports {
    commands: PubSub<Command>,
    _measurement_service: PubSub<MeasurementFrame>,
    _events: Vec<Event>,
    frames: Publisher<ipc::Service, MeasurementFrame, ()>,
    frame_wake: Notifier<ipc::Service>,
    command_rx: Subscriber<ipc::Service, Command, ()>,
    command_wait: Waiter,
    control_rx: Subscriber<ipc::Service, PlantControl, ()>,
    control_wait: Waiter,
    status_tx: Publisher<ipc::Service, PlantStatus, ()>,
    wait: WaitMode,
}

fn bus_err(e: impl std::fmt::Debug) -> anyhow::Error {
    anyhow!("{e:?}")
}

impl Ports {
    fn open(bus: &Bus, wait: WaitMode) -> anyhow::Result<Self> {
        let measurements = bus.measurements(Access::Open)?;
        let measurements_event = bus.measurements_event(Access::Open)?;
        let commands = bus.commands(Access::Open)?;
        let commands_event = bus.commands_event(Access::Open)?;
        let control = bus.control(Access::Open)?;
        let control_event = bus.control_event(Access::Open)?;
        let status = bus.status(Access::Open)?;
        let frames = measurements
            .publisher_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the measurement publisher")?;
        let frame_wake = measurements_event
            .notifier_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the measurement notifier")?;
        let command_rx = commands
            .subscriber_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the command subscriber")?;
        let command_listener = match wait {
            WaitMode::Block => Some(
                commands_event
                    .listener_builder()
                    .create()
                    .map_err(bus_err)
                    .context("cannot create the command listener")?,
            ),
            WaitMode::Spin => None,
        };
        let control_rx = control
            .subscriber_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the control subscriber")?;
        let control_listener = control_event
            .listener_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the control listener")?;
        let status_tx = status
            .publisher_builder()
            .create()
            .map_err(bus_err)
            .context("cannot create the status publisher")?;
        Ok(Self {
            commands,
            _measurement_service: measurements,
            _events: vec![measurements_event, commands_event, control_event],
            frames,
            frame_wake,
            command_rx,
            command_wait: Waiter::new(wait, command_listener),
            control_rx,
            control_wait: Waiter::new(WaitMode::Block, Some(control_listener)),
            status_tx,
            wait,
        })
    }

    fn status(&self, tick: u64, phase: u32, robot: u32, active: usize) {
        // Status is advisory: a full or missing orchestrator must not stop the physics.
        let _ = self.status_tx.send_copy(PlantStatus {
            tick,
            phase,
            robot,
            active_robots: active as u32,
            _pad: 0,
        });
    }

    fn publish(&self, frame: &MeasurementFrame) -> anyhow::Result<()> {
        let sample = self
            .frames
            .loan_uninit()
            .map_err(bus_err)
            .context("cannot loan a frame")?;
        sample
            .write_payload(*frame)
            .send()
            .map_err(bus_err)
            .context("cannot send a frame")?;
        if self.wait == WaitMode::Block {
            self.frame_wake
                .notify()
                .map_err(bus_err)
                .context("cannot notify the agents")?;
        }
        Ok(())
    }

    /// Applies pending control messages; `Err(Stopped)` on a stop request.
    fn drain_control(&self, permit: &mut u64) -> Result<(), Halt> {
        while let Some(s) = self.control_rx.receive().map_err(bus_err)? {
            match s.payload().kind {
                control_kind::STOP => return Err(Halt::Stopped),
                control_kind::RUN_UNTIL => *permit = s.payload().tick,
                other => eprintln!("plant: ignoring unknown control message kind {other}"),
            }
        }
        Ok(())
    }
}

/// Converts a measurement into its bus slot.
fn slot_of(m: &Measurement) -> RobotMeasurement {
    let (has_leader, separation_m, bearing_rad) = match m.sensed {
        Some(s) => (1, s.separation, s.bearing),
        None => (0, 0.0, 0.0),
    };
    RobotMeasurement {
        active: 1,
        has_leader,
        x_m: m.own.x,
        y_m: m.own.y,
        theta_rad: m.own.theta,
        v_mps: m.own.v,
        w_radps: m.own.w,
        separation_m,
        bearing_rad,
    }
}

/// Runs the simulation; returns the exit code.
pub fn run(
    names: &ServiceNames,
    config: &PlantConfig,
    log_path: &Path,
    settings: Settings,
    stop: &AtomicBool,
) -> anyhow::Result<u8> {
    if let Some(r) = config.robots.iter().find(|r| r.id as usize >= MAX_ROBOTS) {
        anyhow::bail!(
            "robot id {} is above the bus limit of {} robots",
            r.id,
            MAX_ROBOTS
        );
    }
    let bus = Bus::new(names.clone(), &names.plant_node())?;
    let ports = Ports::open(&bus, settings.wait)?;
    let file =
        File::create(log_path).with_context(|| format!("cannot create {}", log_path.display()))?;
    let mut log = TrajectoryWriter::new(BufWriter::new(file))?;
    let mut plant = config.plant();
    let ids: Vec<u32> = plant.ids().collect();
    ports.status(0, phase::STARTING, 0, ids.len());

    let mut tick = 0;
    let outcome = match await_hellos(&ports, &ids, settings, stop) {
        Ok(()) => run_ticks(
            &ports, &mut plant, config, &ids, &mut log, settings, stop, &mut tick,
        ),
        Err(halt) => Err(halt),
    };

    // Tell the agents, keep the log, report.
    let frame = MeasurementFrame {
        tick,
        t_s: tick as f64 * config.step,
        flags: FRAME_STOP,
        ..MeasurementFrame::default()
    };
    let stop_sent = ports.publish(&frame);
    let flushed = log
        .finish()
        .with_context(|| format!("cannot write {}", log_path.display()));
    let (code, ph, robot) = match &outcome {
        Ok(()) => (exit::FINISHED, phase::FINISHED, 0),
        Err(Halt::Stopped) => (exit::STOPPED, phase::STOPPED, 0),
        Err(Halt::TimedOut { robot }) => (exit::TIMED_OUT, phase::TIMED_OUT, *robot),
        Err(Halt::Failed(_)) => (exit::FAILED, phase::FAILED, 0),
    };
    let code = if flushed.is_err() { exit::FAILED } else { code };
    ports.status(
        tick,
        if flushed.is_err() { phase::FAILED } else { ph },
        robot,
        ids.len(),
    );
    if let Err(Halt::TimedOut { robot }) = &outcome {
        eprintln!(
            "plant: robot {robot} sent no command for tick {tick} within {:?}",
            settings.tick_timeout
        );
    }
    if stop_sent.is_ok() {
        await_agents_leaving(&ports, Duration::from_secs(2));
    }
    flushed?;
    if let Err(Halt::Failed(e)) = outcome {
        return Err(e);
    }
    Ok(code)
}

/// Waits until every expected robot said hello (its ports exist, so it will see tick 0).
fn await_hellos(
    ports: &Ports,
    ids: &[u32],
    settings: Settings,
    stop: &AtomicBool,
) -> Result<(), Halt> {
    let mut ready = [false; MAX_ROBOTS];
    let mut missing = ids.len();
    let started = Instant::now();
    let mut permit = u64::MAX;
    let waited = ports.command_wait.wait(
        || -> Result<Option<()>, Halt> {
            while let Some(s) = ports.command_rx.receive().map_err(bus_err)? {
                let c = s.payload();
                if c.kind != command_kind::HELLO {
                    continue;
                }
                if c.schema != SCHEMA_VERSION {
                    return Err(Halt::Failed(anyhow!(
                        "robot {} (pid {}) speaks bus schema v{}, the plant v{SCHEMA_VERSION}: rebuild every binary together",
                        c.robot,
                        c.pid,
                        c.schema
                    )));
                }
                let i = c.robot as usize;
                if ids.contains(&c.robot) && !ready[i] {
                    ready[i] = true;
                    missing -= 1;
                }
            }
            Ok((missing == 0).then_some(()))
        },
        || {
            if stop.load(Ordering::Relaxed) {
                return Err(Halt::Stopped);
            }
            ports.drain_control(&mut permit)?;
            if started.elapsed() > settings.startup_timeout {
                // The robots are named below, once `ready` is free again.
                return Err(Halt::TimedOut { robot: u32::MAX });
            }
            Ok(())
        },
        |e| Halt::Failed(anyhow!("command listener failed: {e}")),
    );
    match waited {
        Err(Halt::TimedOut { .. }) => {
            let absent: Vec<String> = ids
                .iter()
                .filter(|id| !ready[**id as usize])
                .map(u32::to_string)
                .collect();
            Err(Halt::Failed(anyhow!(
                "no hello from robot(s) {} within {:?}",
                absent.join(", "),
                settings.startup_timeout
            )))
        }
        other => other,
    }
}

#[allow(clippy::too_many_arguments)]
fn run_ticks(
    ports: &Ports,
    plant: &mut plant::Plant,
    config: &PlantConfig,
    ids: &[u32],
    log: &mut TrajectoryWriter<BufWriter<File>>,
    settings: Settings,
    stop: &AtomicBool,
    tick: &mut u64,
) -> Result<(), Halt> {
    let h = config.step;
    let mut permit = if settings.paced { 0 } else { u64::MAX };
    let mut frame = MeasurementFrame::default();
    let mut measurements: Vec<Option<Measurement>> = vec![None; MAX_ROBOTS];
    let mut answers: Vec<Option<Command>> = vec![None; MAX_ROBOTS];
    loop {
        let k = *tick;
        // At the tick boundary: control, signals, pacing.
        ports.drain_control(&mut permit)?;
        if stop.load(Ordering::Relaxed) {
            return Err(Halt::Stopped);
        }
        if k > permit {
            ports.control_wait.wait(
                || -> Result<Option<()>, Halt> {
                    ports.drain_control(&mut permit)?;
                    Ok((k <= permit).then_some(()))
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

        // 1. Every robot's measurements at t_k.
        let t = k as f64 * h;
        frame.tick = k;
        frame.t_s = t;
        frame.active_robots = ids.len() as u32;
        for &id in ids {
            let m = plant.measure(id).expect("an active robot is in the plant");
            frame.robots[id as usize] = slot_of(&m);
            measurements[id as usize] = Some(m);
        }
        ports.publish(&frame)?;

        // 2.-3. happen in the agents; wait for every active robot's command of tick k.
        collect_commands(ports, ids, k, &mut answers, settings, stop)?;

        // The log rows of tick k, in robot-id order.
        for &id in ids {
            let (m, c) = (
                measurements[id as usize].as_ref().expect("measured"),
                answers[id as usize].as_ref().expect("answered"),
            );
            if let Some(row) = plant.row(k, t, id, m, [c.u_r_v, c.u_l_v], c.e) {
                log.push(&row).context("cannot write the trajectory log")?;
            }
        }

        // 4. Integrate over [t_k, t_{k+1}], skipped at the last tick.
        if config.last_tick == Some(k) {
            return Ok(());
        }
        plant.step(t, h, |id| {
            let c = answers[id as usize].as_ref().expect("answered");
            Vector2::new(c.u_r_v, c.u_l_v)
        });
        *tick += 1;
        if tick.is_multiple_of(128) {
            ports.status(*tick, phase::RUNNING, 0, ids.len());
        }
    }
}

/// Waits for the command of tick `k` of every robot in `ids`.
fn collect_commands(
    ports: &Ports,
    ids: &[u32],
    k: u64,
    answers: &mut [Option<Command>],
    settings: Settings,
    stop: &AtomicBool,
) -> Result<(), Halt> {
    for &id in ids {
        answers[id as usize] = None;
    }
    let mut missing = ids.len();
    let started = Instant::now();
    let mut permit = u64::MAX;
    let waited = ports.command_wait.wait(
        || -> Result<Option<()>, Halt> {
            while let Some(s) = ports.command_rx.receive().map_err(bus_err)? {
                let c = *s.payload();
                let slot = c.robot as usize;
                if c.kind == command_kind::VOLTAGES
                    && c.tick == k
                    && slot < MAX_ROBOTS
                    && ids.contains(&c.robot)
                    && answers[slot].is_none()
                {
                    answers[slot] = Some(c);
                    missing -= 1;
                }
            }
            Ok((missing == 0).then_some(()))
        },
        || {
            if stop.load(Ordering::Relaxed) {
                return Err(Halt::Stopped);
            }
            ports.drain_control(&mut permit)?;
            if started.elapsed() > settings.tick_timeout {
                return Err(Halt::TimedOut { robot: u32::MAX });
            }
            Ok(())
        },
        |e| Halt::Failed(anyhow!("command listener failed: {e}")),
    );
    match waited {
        Err(Halt::TimedOut { .. }) => {
            let robot = ids
                .iter()
                .copied()
                .find(|id| answers[*id as usize].is_none())
                .unwrap_or(0);
            Err(Halt::TimedOut { robot })
        }
        other => other,
    }
}

/// After the stop frame: give the agents time to read it and close their ports.
fn await_agents_leaving(ports: &Ports, grace: Duration) {
    let started = Instant::now();
    while ports.commands.dynamic_config().number_of_publishers() > 0 && started.elapsed() < grace {
        std::thread::sleep(Duration::from_millis(2));
    }
}
