//! The plant's side of the lockstep (SPEC section 7): steps 1 and 4 here, steps 2 and 3 in the
//! agents, the bus in between; and membership changes at tick boundaries.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::messages::{
    command_kind, control_kind, event_kind, phase, FRAME_STOP, NO_ROBOT, NO_TICK,
};
use bus_types::{
    Bus, Command, MeasurementFrame, PlantControl, RobotMeasurement, ServiceNames, WaitMode,
    MAX_ROBOTS, SCHEMA_VERSION,
};
use iceoryx2::prelude::PortFactory as _;
use nalgebra::Vector2;
use plant::log::{AdaptationRow, LinkRow, RunLog};
use plant::wire::slot_of;
use plant::{slot_pose, Friction, LeaderLink, Measurement, Plant, PlantConfig, Pose};

use crate::ports::{bus_err, Ports};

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
    /// A robot's state or command went non-finite or out of its sanity bounds.
    pub const NUMERICAL_FAULT: u8 = 5;
}

/// How far behind its slot a joining follower starts by default, in m.
const JOIN_BEHIND: f64 = 1.0;

/// How long a requested join may wait for the joiner's hello before it is dropped.
const JOIN_TIMEOUT: Duration = Duration::from_secs(20);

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
            .filter_map(bus_types::bench::cpu_time_ns)
            .sum()
    }

    fn report(&self, ticks_done: u64) -> bus_types::bench::BenchReport {
        let (wall_s, cpu_s) = match self.started {
            Some((t0, c0)) => (
                t0.elapsed().as_secs_f64(),
                self.cpu_now().saturating_sub(c0) as f64 * 1e-9,
            ),
            None => (0.0, 0.0),
        };
        let h = &self.latency;
        bus_types::bench::BenchReport {
            warmup_ticks: self.settings.warmup,
            ticks: ticks_done.saturating_sub(self.settings.warmup),
            latency_ns: bus_types::bench::percentiles(h),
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

impl From<plant::NumericalFault> for Halt {
    fn from(f: plant::NumericalFault) -> Self {
        Halt::Numerical(f)
    }
}

/// A follower that asked to join and is not in yet.
struct PendingJoin {
    robot: u32,
    link: LeaderLink,
    friction: Friction,
    pose: Option<Pose>,
    hello: bool,
    since: Instant,
}

/// A robot that leaves at the boundary of tick `at`.
struct Leaving {
    robot: u32,
    reassign: bool,
    at: u64,
}

/// Reads control messages; a stop request ends the wait at once, the others are kept for the
/// next tick boundary.
fn read_control(ports: &Ports, deferred: &mut Vec<PlantControl>) -> Result<(), Halt> {
    while let Some(s) = ports.control_rx.receive().map_err(bus_err)? {
        let c = *s.payload();
        if c.kind == control_kind::STOP {
            return Err(Halt::Stopped);
        }
        deferred.push(c);
    }
    Ok(())
}

/// Where the run's logs go.
#[derive(Debug, Clone)]
pub struct LogPaths {
    /// `trajectory.csv` (SPEC section 8).
    pub trajectory: std::path::PathBuf,
    /// `adaptation.csv`.
    pub adaptation: std::path::PathBuf,
    /// `link.csv`, if kept.
    pub link: Option<std::path::PathBuf>,
}

/// Runs the simulation; returns the exit code.
pub fn run(
    names: &ServiceNames,
    config: &PlantConfig,
    logs: &LogPaths,
    settings: Settings,
    bench: Option<BenchSettings>,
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
    let open = |p: &Path| {
        File::create(p)
            .map(BufWriter::new)
            .with_context(|| format!("cannot create {}", p.display()))
    };
    let log_path = logs.trajectory.as_path();
    let log = RunLog::new(open(log_path)?, open(&logs.adaptation)?)?;
    let log = match &logs.link {
        Some(p) => log.with_link(open(p)?)?,
        None => log,
    };
    let plant = config.plant();
    let ids: Vec<u32> = plant.ids().collect();
    ports.status(0, phase::STARTING, 0, ids.len());

    let mut run = Lockstep {
        ports: &ports,
        plant,
        step: config.step,
        last_tick: config.last_tick,
        settings,
        stop,
        ids,
        joins: Vec::new(),
        leaving: Vec::new(),
        deferred: Vec::new(),
        hellos: Vec::new(),
        permit: if settings.paced { 0 } else { u64::MAX },
        tick: 0,
        log,
        pending: Vec::with_capacity(MAX_ROBOTS),
        rejected: Rejected::default(),
        pending_done: 0,
        bench: bench.map(|settings| Bench {
            settings,
            latency: bus_types::bench::latency_histogram(),
            started: None,
            pids: Vec::new(),
        }),
    };
    let outcome = match run.await_hellos() {
        Ok(()) => run.run_ticks(),
        Err(halt) => Err(halt),
    };
    let tick = run.tick;
    let active = run.ids.len();
    if let Some(b) = &run.bench {
        let report = b.report(tick + u64::from(outcome.is_ok()));
        std::fs::write(
            &b.settings.out,
            serde_json::to_string_pretty(&report)? + "\n",
        )
        .with_context(|| format!("cannot write {}", b.settings.out.display()))?;
    }

    // Tell the agents, keep the log, report.
    let frame = MeasurementFrame {
        tick,
        t_s: tick as f64 * config.step,
        flags: FRAME_STOP,
        ..MeasurementFrame::default()
    };
    let stop_sent = ports.publish(&frame);
    // Rows of completed ticks still waiting to be formatted go out before the files close.
    let pending_written = run.flush_pending();
    let flushed = run
        .log
        .finish()
        .with_context(|| format!("cannot write {}", log_path.display()))
        .and(pending_written.map_err(|_| anyhow!("cannot write {}", log_path.display())));
    let (code, ph, robot) = match &outcome {
        Ok(()) => (exit::FINISHED, phase::FINISHED, 0),
        Err(Halt::Stopped) => (exit::STOPPED, phase::STOPPED, 0),
        Err(Halt::TimedOut { robot }) => (exit::TIMED_OUT, phase::TIMED_OUT, *robot),
        Err(Halt::Numerical(f)) => (exit::NUMERICAL_FAULT, phase::FAILED, f.robot),
        Err(Halt::Failed(_)) => (exit::FAILED, phase::FAILED, 0),
    };
    let (code, ph) = if flushed.is_err() {
        (exit::FAILED, phase::FAILED)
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
    if let Err(Halt::Numerical(f)) = &outcome {
        eprintln!("plant: error: {f}");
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

/// The state of a running lockstep.
struct Lockstep<'a> {
    ports: &'a Ports,
    plant: Plant,
    step: f64,
    last_tick: Option<u64>,
    settings: Settings,
    stop: &'a AtomicBool,
    /// Active robots, ascending: the order of the log rows.
    ids: Vec<u32>,
    joins: Vec<PendingJoin>,
    leaving: Vec<Leaving>,
    /// Control messages read mid-tick, applied at the next boundary.
    deferred: Vec<PlantControl>,
    /// Robots that said hello since the last boundary.
    hellos: Vec<u32>,
    permit: u64,
    /// The tick being worked on.
    tick: u64,
    log: RunLog<BufWriter<File>>,
    /// Commands not acted on.
    rejected: Rejected,
    /// The previous tick's rows, written while the next tick's commands are awaited.
    pending: Vec<(plant::log::TrajectoryRow, AdaptationRow, Option<LinkRow>)>,
    /// How many of `pending` are written.
    pending_done: usize,
    bench: Option<Bench>,
}

impl Lockstep<'_> {
    /// Waits until every robot of the configuration said hello (its ports exist, so it will see
    /// tick 0).
    fn await_hellos(&mut self) -> Result<(), Halt> {
        let ports = self.ports;
        let (ids, stop, settings) = (&self.ids, self.stop, self.settings);
        let mut ready = [false; MAX_ROBOTS];
        let mut missing = ids.len();
        let started = Instant::now();
        let deferred = &mut self.deferred;
        let rejected = &mut self.rejected;
        let mut pids = Vec::new();
        let waited = ports.command_wait.wait(
            || -> Result<Option<()>, Halt> {
                while let Some(s) = ports.command_rx.receive().map_err(bus_err)? {
                    let c = s.payload();
                    if c.kind != command_kind::HELLO {
                        continue;
                    }
                    if let Err(why) = check_hello(c) {
                        rejected.note(c, why);
                        continue;
                    }
                    let i = c.robot as usize;
                    if ids.contains(&c.robot) && !ready[i] {
                        ready[i] = true;
                        missing -= 1;
                        pids.push(c.pid);
                    }
                }
                Ok((missing == 0).then_some(()))
            },
            || {
                if stop.load(Ordering::Relaxed) {
                    return Err(Halt::Stopped);
                }
                read_control(ports, deferred)?;
                if started.elapsed() > settings.startup_timeout {
                    // The robots are named below, once `ready` is free again.
                    return Err(Halt::TimedOut { robot: NO_ROBOT });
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
            other => {
                if let Some(b) = &mut self.bench {
                    b.pids = pids;
                }
                other
            }
        }
    }

    fn run_ticks(&mut self) -> Result<(), Halt> {
        let h = self.step;
        let mut frame = MeasurementFrame::default();
        let mut measurements: Vec<Option<Measurement>> = vec![None; MAX_ROBOTS];
        let mut answers: Vec<Option<Command>> = vec![None; MAX_ROBOTS];
        loop {
            let k = self.tick;
            // At the tick boundary: control, membership, signals, pacing.
            self.boundary(k)?;

            // 1. Every robot's measurements at t_k, of states that are sane.
            self.plant.check_states(k)?;
            let t = k as f64 * h;
            frame.tick = k;
            frame.t_s = t;
            frame.active_robots = self.ids.len() as u32;
            frame.robots = [RobotMeasurement::default(); MAX_ROBOTS];
            for &id in &self.ids {
                let m = self
                    .plant
                    .measure(id)
                    .expect("an active robot is in the plant");
                let leader = self
                    .plant
                    .robot(id)
                    .and_then(|r| r.link)
                    .map_or(NO_ROBOT, |l| l.leader);
                frame.robots[id as usize] = slot_of(&m, leader, self.next_leader(leader, k));
                measurements[id as usize] = Some(m);
            }
            if let Some(b) = &mut self.bench {
                if k == b.settings.warmup {
                    b.started = Some((Instant::now(), b.cpu_now()));
                }
            }
            let published = Instant::now();
            self.ports.publish(&frame)?;

            // 2.-3. happen in the agents; wait for every active robot's command of tick k.
            self.collect_commands(k, &mut answers)?;
            for &id in &self.ids {
                let c = answers[id as usize].as_ref().expect("answered");
                self.plant.check_voltages(id, k, [c.u_r_v, c.u_l_v])?;
            }
            if let Some(b) = &mut self.bench {
                if k >= b.settings.warmup {
                    let ns = published.elapsed().as_nanos() as u64;
                    b.latency.saturating_record(ns.max(1));
                }
            }

            // The log rows of tick k, in robot-id order: formatted while the next tick's commands
            // are awaited; what is left of the previous tick's goes out first.
            self.flush_pending()?;
            for &id in &self.ids {
                let (m, c) = (
                    measurements[id as usize].as_ref().expect("measured"),
                    answers[id as usize].as_ref().expect("answered"),
                );
                if let Some(row) = self.plant.row(k, t, id, m, [c.u_r_v, c.u_l_v], c.e) {
                    let nn = AdaptationRow {
                        tick: k,
                        t,
                        robot: id,
                        w1_norm: c.w1_norm,
                        w2_norm: c.w2_norm,
                        rho_hat: c.rho_hat,
                    };
                    // A follower's row of link.csv (formatted only if the log is kept).
                    let link = m.sensed.and_then(|_| {
                        let leader = self.plant.robot(id)?.link?.leader;
                        Some(LinkRow {
                            tick: k,
                            t,
                            robot: id,
                            leader,
                            sent: (c.heard_tick != NO_TICK).then_some(c.heard_tick),
                        })
                    });
                    self.pending.push((row, nn, link));
                }
            }
            if self.last_tick == Some(k) {
                self.flush_pending()?;
            }

            // 4. Integrate over [t_k, t_{k+1}], skipped at the last tick.
            if self.last_tick == Some(k) {
                return Ok(());
            }
            self.plant.step(t, h, |id| {
                let c = answers[id as usize].as_ref().expect("answered");
                Vector2::new(c.u_r_v, c.u_l_v)
            });
            self.tick += 1;
            if self.tick.is_multiple_of(128) {
                self.ports
                    .status(self.tick, phase::RUNNING, 0, self.ids.len());
            }
        }
    }

    /// The leader that a follower of `leader` will sense from tick `k + 1` on.
    fn next_leader(&self, leader: u32, k: u64) -> u32 {
        let handed_on = self
            .leaving
            .iter()
            .any(|l| l.robot == leader && l.reassign && l.at == k + 1);
        match self.plant.robot(leader).and_then(|r| r.link) {
            Some(own) if handed_on => own.leader,
            _ => leader,
        }
    }

    /// Everything that happens between two ticks, before tick `k`'s measurements.
    fn boundary(&mut self, k: u64) -> Result<(), Halt> {
        read_control(self.ports, &mut self.deferred)?;
        if self.stop.load(Ordering::Relaxed) {
            return Err(Halt::Stopped);
        }
        let mut changed = false;
        for c in std::mem::take(&mut self.deferred) {
            changed |= self.apply_control(&c, k);
        }
        changed |= self.apply_leaving(k);
        changed |= self.admit_joins(k);
        if changed {
            self.ports.status(k, phase::RUNNING, 0, self.ids.len());
        }
        if k > self.permit {
            let ports = self.ports;
            let stop = self.stop;
            let (permit, deferred) = (&mut self.permit, &mut self.deferred);
            ports.control_wait.wait(
                || -> Result<Option<()>, Halt> {
                    read_control(ports, deferred)?;
                    deferred.retain(|c| {
                        if c.kind == control_kind::RUN_UNTIL {
                            *permit = c.tick;
                            false
                        } else {
                            true
                        }
                    });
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

    /// Applies one control message at boundary `k`; returns whether membership changed.
    fn apply_control(&mut self, c: &PlantControl, k: u64) -> bool {
        match c.kind {
            control_kind::RUN_UNTIL => {
                self.permit = c.tick;
                false
            }
            control_kind::ADD_ROBOT => {
                let id = c.robot;
                if id as usize >= MAX_ROBOTS
                    || self.ids.contains(&id)
                    || self.joins.iter().any(|j| j.robot == id)
                {
                    eprintln!("plant: ignoring a join of robot {id}: the id is taken or too large");
                    return false;
                }
                self.joins.push(PendingJoin {
                    robot: id,
                    link: LeaderLink {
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
                    hello: self.hellos.contains(&id),
                    since: Instant::now(),
                });
                false
            }
            control_kind::REMOVE_ROBOT => {
                let id = c.robot;
                if let Some(i) = self.joins.iter().position(|j| j.robot == id) {
                    self.joins.remove(i);
                    self.ports.event(event_kind::JOIN_DROPPED, id, k, NO_ROBOT);
                    return false;
                }
                let followers: Vec<u32> = self.followers_of(id);
                let has_leader = self.plant.robot(id).and_then(|r| r.link).is_some();
                if !self.ids.contains(&id)
                    || (!followers.is_empty() && (c.reassign == 0 || !has_leader))
                {
                    eprintln!("plant: ignoring the removal of robot {id}: not active, or its followers would have no leader");
                    return false;
                }
                // It takes part in tick k; its followers learn their new leader in frame k.
                self.leaving.push(Leaving {
                    robot: id,
                    reassign: c.reassign != 0,
                    at: k + 1,
                });
                false
            }
            other => {
                eprintln!("plant: ignoring unknown control message kind {other}");
                false
            }
        }
    }

    fn followers_of(&self, id: u32) -> Vec<u32> {
        self.ids
            .iter()
            .copied()
            .filter(|f| self.plant.robot(*f).and_then(|r| r.link).map(|l| l.leader) == Some(id))
            .collect()
    }

    /// Removes the robots due to leave at boundary `k`, handing their followers on.
    fn apply_leaving(&mut self, k: u64) -> bool {
        let due: Vec<Leaving> = {
            let (due, rest) = std::mem::take(&mut self.leaving)
                .into_iter()
                .partition(|l| l.at <= k);
            self.leaving = rest;
            due
        };
        for l in &due {
            let own = self.plant.robot(l.robot).and_then(|r| r.link);
            if l.reassign {
                if let Some(own) = own {
                    for f in self.followers_of(l.robot) {
                        let old = self
                            .plant
                            .robot(f)
                            .and_then(|r| r.link)
                            .expect("a follower");
                        self.plant.set_link(
                            f,
                            Some(LeaderLink {
                                leader: own.leader,
                                ..old
                            }),
                        );
                        self.ports.event(event_kind::RELINKED, f, k, own.leader);
                    }
                }
            }
            self.plant.remove_robot(l.robot);
            self.ids.retain(|id| *id != l.robot);
            self.ports.event(event_kind::LEFT, l.robot, k, NO_ROBOT);
        }
        !due.is_empty()
    }

    /// Admits the joins whose agent said hello; drops those that waited too long.
    fn admit_joins(&mut self, k: u64) -> bool {
        for id in std::mem::take(&mut self.hellos) {
            if let Some(j) = self.joins.iter_mut().find(|j| j.robot == id) {
                j.hello = true;
            }
        }
        let mut changed = false;
        let d = self.plant.params().body.front_offset;
        for j in std::mem::take(&mut self.joins) {
            let leader = self.plant.robot(j.link.leader).map(|r| r.body.state);
            match (j.hello, leader) {
                (true, Some(ls)) => {
                    // Default: 1 m behind its slot, at rest, with the leader's heading.
                    let pose = j.pose.unwrap_or_else(|| {
                        let lp = Pose {
                            x: ls.x,
                            y: ls.y,
                            theta: ls.theta,
                        };
                        slot_pose(&lp, j.link.separation, j.link.bearing, d, JOIN_BEHIND)
                    });
                    self.plant
                        .add_robot(j.robot, pose, j.friction, Some(j.link));
                    let at = self.ids.partition_point(|id| *id < j.robot);
                    self.ids.insert(at, j.robot);
                    self.ports
                        .event(event_kind::JOINED, j.robot, k, j.link.leader);
                    changed = true;
                }
                (_, None) => {
                    eprintln!(
                        "plant: dropping the join of robot {}: its leader {} is not in the simulation",
                        j.robot, j.link.leader
                    );
                    self.ports
                        .event(event_kind::JOIN_DROPPED, j.robot, k, NO_ROBOT);
                }
                (false, _) if j.since.elapsed() > JOIN_TIMEOUT => {
                    eprintln!(
                        "plant: dropping the join of robot {}: no hello within {JOIN_TIMEOUT:?}",
                        j.robot
                    );
                    self.ports
                        .event(event_kind::JOIN_DROPPED, j.robot, k, NO_ROBOT);
                }
                (false, _) => self.joins.push(j),
            }
        }
        changed
    }

    /// Writes every pending row.
    fn flush_pending(&mut self) -> Result<(), Halt> {
        for (row, nn, link) in &self.pending[self.pending_done..] {
            self.log
                .push(row, nn, link.as_ref())
                .context("cannot write the trajectory log")?;
        }
        self.pending.clear();
        self.pending_done = 0;
        Ok(())
    }

    /// Waits for the command of tick `k` of every active robot.
    fn collect_commands(&mut self, k: u64, answers: &mut [Option<Command>]) -> Result<(), Halt> {
        let ports = self.ports;
        let (ids, stop, settings) = (&self.ids, self.stop, self.settings);
        let (hellos, deferred) = (&mut self.hellos, &mut self.deferred);
        let rejected = &mut self.rejected;
        let (pending, done, log) = (&self.pending, &mut self.pending_done, &mut self.log);
        for &id in ids {
            answers[id as usize] = None;
        }
        let mut missing = ids.len();
        let started = Instant::now();
        let waited = ports.command_wait.wait(
            || -> Result<Option<()>, Halt> {
                while let Some(s) = ports.command_rx.receive().map_err(bus_err)? {
                    let c = *s.payload();
                    match c.kind {
                        command_kind::VOLTAGES => match check_voltages(&c, k, ids, answers) {
                            Ok(()) => {
                                answers[c.robot as usize] = Some(c);
                                missing -= 1;
                            }
                            Err(why) => rejected.note(&c, why),
                        },
                        command_kind::HELLO => match check_hello(&c) {
                            // An agent repeats its hello until it sees itself in a frame.
                            Ok(()) if ids.contains(&c.robot) => {}
                            Ok(()) => {
                                if !hellos.contains(&c.robot) {
                                    hellos.push(c.robot);
                                }
                            }
                            Err(why) => rejected.note(&c, why),
                        },
                        other => rejected.note(&c, format!("unknown command kind {other}")),
                    }
                }
                if missing > 0 {
                    // Use the wait: format one row of the previous tick.
                    if let Some((row, nn, link)) = pending.get(*done) {
                        log.push(row, nn, link.as_ref())
                            .context("cannot write the trajectory log")?;
                        *done += 1;
                    }
                }
                Ok((missing == 0).then_some(()))
            },
            || {
                if stop.load(Ordering::Relaxed) {
                    return Err(Halt::Stopped);
                }
                read_control(ports, deferred)?;
                if started.elapsed() > settings.tick_timeout {
                    return Err(Halt::TimedOut { robot: NO_ROBOT });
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
                    .unwrap_or(NO_ROBOT);
                Err(Halt::TimedOut { robot })
            }
            other => other,
        }
    }
}

/// Why a command must not be acted on, if it must not.
fn check_schema(c: &Command) -> Result<(), String> {
    match c.schema {
        SCHEMA_VERSION => Ok(()),
        other => Err(format!(
            "it speaks bus schema v{other}, the plant v{SCHEMA_VERSION} (rebuild every binary together)"
        )),
    }
}

fn check_hello(c: &Command) -> Result<(), String> {
    check_schema(c)?;
    if c.robot as usize >= MAX_ROBOTS {
        return Err(format!(
            "robot id {} is above the bus limit of {MAX_ROBOTS} robots",
            c.robot
        ));
    }
    Ok(())
}

fn check_voltages(
    c: &Command,
    k: u64,
    ids: &[u32],
    answers: &[Option<Command>],
) -> Result<(), String> {
    check_schema(c)?;
    if !ids.contains(&c.robot) {
        return Err(format!("robot {} is not in the simulation", c.robot));
    }
    if c.tick != k {
        return Err(format!("it answers tick {} during tick {k}", c.tick));
    }
    if answers[c.robot as usize].is_some() {
        return Err(format!(
            "a second command for tick {k}; the first one counts"
        ));
    }
    Ok(())
}

/// Commands the plant refused to act on: each distinct reason of each sender is logged once.
#[derive(Default)]
struct Rejected {
    seen: Vec<(u32, u32, String)>,
    repeats: u64,
}

impl Rejected {
    fn note(&mut self, c: &Command, why: String) {
        // The reason without its numbers, so that one bad sender is logged once.
        let kind: String = why.chars().filter(|ch| !ch.is_ascii_digit()).collect();
        if self
            .seen
            .iter()
            .any(|(r, p, w)| (*r, *p) == (c.robot, c.pid) && *w == kind)
        {
            self.repeats += 1;
            return;
        }
        eprintln!(
            "plant: ignored a command from robot {} (pid {}): {why}",
            c.robot, c.pid
        );
        self.seen.push((c.robot, c.pid, kind));
    }

    /// Says how many more were ignored.
    fn report(&self) {
        if self.repeats > 0 {
            eprintln!(
                "plant: ignored {} more such commands (logged once each above)",
                self.repeats
            );
        }
    }
}

/// After the stop frame: give the agents time to read it and close their ports.
fn await_agents_leaving(ports: &Ports, grace: Duration) {
    let started = Instant::now();
    while ports.commands.dynamic_config().number_of_publishers() > 0 && started.elapsed() < grace {
        std::thread::sleep(Duration::from_millis(2));
    }
}
