//! The bare transport row: the iceoryx2 lockstep with nothing else in it.
//!
//! The same processes (a plant side and one agent process per robot), the same messages
//! (the measurement frame from the plant side, each agent's [`Share`] published before it
//! reads its leader's, then its [`Command`]), the same services (opened through [`Bus`], with the
//! same names and QoS, on a simulation of its own, `bench-bare-PID`), the same waits
//! ([`Waiter`] in the resolved [`WaitMode`], the same [`Placement`](bus_types::wait::Placement)) and the same lockstep
//! (the plant side waits for all N commands of tick k before it publishes tick k + 1; a follower
//! waits for its leader's share of tick k), the same leader-follower topology as the scenario
//! the iceoryx2 row runs, and the same timing: from just before tick k's frame is published to
//! the last command of tick k received.
//!
//! What it leaves out is everything of ours: no plant integration, no controller, no log, no
//! status or control traffic; the payloads hold the tick and constants. So the iceoryx2 row
//! minus this row is what the stack's maths, logging and bookkeeping cost per tick.
//!
//! The plant side runs in the bench process, which creates every service before the agents
//! start and removes them all when the run ends; the agents are the hidden `bench-bare-agent`
//! subcommand of the orchestrator binary. They run the agent runtime's own ports
//! ([`agent_runtime::ports::Ports`]: its services, hello, waits and checks of the plant's
//! frames), not a copy, so that the ports and waits of the two rows are one code.

use std::path::Path;
use std::process::Command as Process;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use agent_runtime::ports::{listener, End, Frame, Ports};
use anyhow::{anyhow, Context as _};
use bus_types::codes::CommandKind;
use bus_types::outbox::SliceOutbox;
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::wait::{WaitMode, Waiter};
use bus_types::BenchReport;
use bus_types::{
    Bus, Capacity, Command, FrameHeader, RobotMeasurement, ServiceNames, Share, SCHEMA_VERSION,
};
use bus_types::{FRAME_STOP, NO_ROBOT};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use lockstep::bench::cpu_time_ns;
use scenario::Scenario;

use crate::cosim::children::{describe, ChildProcess, Role};
use crate::interrupt::Interrupts;

/// Longest wait for one tick's commands, as the iceoryx2 row's `--tick-timeout`.
const TICK_TIMEOUT: Duration = Duration::from_secs(10);

/// Longest wait for every agent's hello.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

/// How long the agents get to exit after the stop frame.
const GRACE: Duration = Duration::from_secs(3);

/// Ticks between two looks at the interrupt counter (an atomic load; rare, to keep the loop bare).
const INTERRUPT_CHECK: u64 = 256;

/// The simulation name of the bare runs of this bench process.
pub fn sim_name() -> String {
    format!("bench-bare-{}", std::process::id())
}

/// The bench process as the plant: it creates every service of the run and holds the
/// plant's ports. Dropping it removes what agents killed on the way left on the bus, then
/// the services.
struct PlantSide {
    bus: Bus,
    _services: (FrameService, CommandService, Vec<Event>),
    _shares: Vec<(PubSub<Share>, Event)>,
    frames: SliceOutbox<RobotMeasurement, FrameHeader>,
    command_rx: Subscriber<ipc::Service, [Command], ()>,
    command_wait: Waiter,
    capacity: Capacity,
    /// Which robots `collect` has heard from, reused tick after tick (no allocation per tick).
    heard: std::cell::RefCell<Vec<bool>>,
}

impl PlantSide {
    fn create(
        names: &ServiceNames,
        ids: &[u32],
        mode: WaitMode,
        capacity: Capacity,
    ) -> anyhow::Result<Self> {
        let bus = Bus::new(names.clone(), &names.plant_node())?;
        let create = Access::Create(capacity);
        let measurements = bus.measurements(create)?;
        let measurements_event = bus.measurements_event(create)?;
        let commands = bus.commands(create)?;
        let commands_event = bus.commands_event(create)?;
        let shares = ids
            .iter()
            .map(|&id| Ok((bus.share(id, create)?, bus.share_event(id, create)?)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let frames = measurements
            .publisher_builder()
            .initial_max_slice_len(capacity.robots as usize)
            .create()
            .map_err(port_error)
            .context("cannot create the measurement publisher")?;
        let frames = SliceOutbox::new(frames, &measurements_event, mode, &names.measurements())?;
        let command_rx = commands
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the command subscriber")?;
        let command_wait = Waiter::new(mode, listener(&commands_event, mode)?);
        Ok(Self {
            bus,
            _services: (
                measurements,
                commands,
                vec![measurements_event, commands_event],
            ),
            _shares: shares,
            frames,
            command_rx,
            command_wait,
            capacity,
            heard: std::cell::RefCell::new(Vec::new()),
        })
    }

    /// Publishes a frame and, in block mode, wakes the agents (as the plant's `Ports::publish`).
    fn publish(&self, header: FrameHeader, entries: &[RobotMeasurement]) -> anyhow::Result<()> {
        Ok(self.frames.send(header, entries)?)
    }

    /// Waits until every robot in `want` (a flag per robot id) sent a command of `kind` (and,
    /// for voltages, of tick `k`). `idle` runs at every idle check of the wait.
    fn collect(
        &self,
        kind: u32,
        k: u64,
        want: &[bool],
        timeout: Duration,
        mut idle: impl FnMut() -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let wanted = want.iter().filter(|w| **w).count();
        {
            let mut heard = self.heard.borrow_mut();
            heard.clear();
            heard.resize(want.len(), false);
        }
        let n = std::cell::Cell::new(0usize);
        let started = Instant::now();
        self.command_wait.wait(
            || -> anyhow::Result<Option<()>> {
                let flags = &mut *self.heard.borrow_mut();
                while let Some(s) = self.command_rx.receive().map_err(port_error)? {
                    for c in s.payload() {
                        let fits = kind != CommandKind::Voltages.as_u32() || c.tick == k;
                        let i = c.robot as usize;
                        if c.kind == kind && fits && want.get(i) == Some(&true) && !flags[i] {
                            flags[i] = true;
                            n.set(n.get() + 1);
                        }
                    }
                }
                Ok((n.get() == wanted).then_some(()))
            },
            || {
                idle()?;
                if started.elapsed() > timeout {
                    let flags = &*self.heard.borrow();
                    let missing: Vec<String> = (0..want.len())
                        .filter(|&i| want[i] && !flags[i])
                        .map(|i| i.to_string())
                        .collect();
                    let what = if kind == CommandKind::Hello.as_u32() {
                        "hello".to_string()
                    } else {
                        format!("command for tick {k}")
                    };
                    return Err(anyhow!(
                        "robot(s) {} sent no {what} within {timeout:?}",
                        missing.join(", ")
                    ));
                }
                Ok(())
            },
            |e| anyhow!("command listener failed: {e}"),
        )
    }
}

impl Drop for PlantSide {
    fn drop(&mut self) {
        // Agents killed on a failure path leave their ports; remove them before our services go.
        let _ = self.bus.node.try_cleanup_dead_nodes();
    }
}

/// An error if an agent has exited (during the run, every agent must be there).
fn check_alive(agents: &mut [ChildProcess]) -> anyhow::Result<()> {
    for a in agents {
        if let Some(s) = a.poll() {
            return Err(anyhow!("{} (pid {}) {}", a.role, a.pid(), describe(s)));
        }
    }
    Ok(())
}

/// Runs one bare lockstep of `scenario`'s robots and topology, `warmup` ticks untimed, in
/// wait mode `mode`, every process on `cpu` if given; returns the plant side's report. A
/// Ctrl-C or SIGTERM (`interrupts`) ends it within [`INTERRUPT_CHECK`] ticks.
pub fn run(
    scenario: &Scenario,
    mode: WaitMode,
    cpu: Option<usize>,
    warmup: u64,
    exe: &Path,
    interrupts: &Interrupts,
) -> anyhow::Result<BenchReport> {
    let capacity = crate::run_config::default_capacity(scenario);
    if let Some(r) = scenario.robots.iter().find(|r| !capacity.holds(r.id)) {
        return Err(anyhow!(
            "robot id {} is above the bus limit of {} robots",
            r.id,
            capacity.robots
        ));
    }
    let last = scenario
        .last_tick()
        .ok_or_else(|| anyhow!("a benchmark needs a finite duration"))?;
    let sim = sim_name();
    let names = ServiceNames::new(&sim);
    let ids: Vec<u32> = scenario.robots.iter().map(|r| r.id).collect();
    let side = PlantSide::create(&names, &ids, mode, capacity)
        .with_context(|| format!("cannot set up the bare lockstep on simulation `{sim}`"))?;
    // Declared after `side`, so dropped first: agents still running on an error are killed
    // before the services go.
    let mut agents = Vec::with_capacity(ids.len());
    for r in &scenario.robots {
        let mut c = Process::new(exe);
        c.arg("bench-bare-agent")
            .arg("--sim")
            .arg(&sim)
            .arg("--robot")
            .arg(r.id.to_string())
            .arg("--wait")
            .arg(mode.to_string());
        if let Some(l) = r.leader {
            c.arg("--leader").arg(l.to_string());
        }
        agents.push(ChildProcess::spawn(Role::Robot(r.id), c, cpu)?);
    }
    let result = lockstep(&side, &mut agents, scenario, warmup, last, interrupts);

    // The stop frame ends the agents, also after a failure; then every one is reaped.
    let stop = FrameHeader {
        flags: FRAME_STOP,
        ..FrameHeader::default()
    };
    let _ = side.publish(
        stop,
        &vec![RobotMeasurement::default(); capacity.robots as usize],
    );
    let mut failed = Vec::new();
    for a in &mut agents {
        let status = match a.wait_for(GRACE) {
            Some(s) => s,
            None => {
                failed.push(format!("{} (pid {}) did not stop", a.role, a.pid()));
                a.shutdown(Duration::from_secs(1))
            }
        };
        if !status.success() && result.is_ok() {
            failed.push(format!("{} (pid {}) {}", a.role, a.pid(), describe(status)));
        }
    }
    drop(agents);
    drop(side);
    let report = result?;
    if !failed.is_empty() {
        return Err(anyhow!("bare lockstep: {}", failed.join("; ")));
    }
    Ok(report)
}

/// The timed loop of the plant side.
fn lockstep(
    side: &PlantSide,
    agents: &mut [ChildProcess],
    scenario: &Scenario,
    warmup: u64,
    last: u64,
    interrupts: &Interrupts,
) -> anyhow::Result<BenchReport> {
    let mut want = vec![false; side.capacity.robots as usize];
    for r in &scenario.robots {
        want[r.id as usize] = true;
    }
    // A wait (for the hellos, for a tick's commands) looks at the interrupts as it looks at
    // the agents: an agent that hangs must not hold a Ctrl-C for the whole timeout.
    let interrupted = || match interrupts.count() {
        0 => Ok(()),
        _ => Err(anyhow!("interrupted; no results written")),
    };
    side.collect(
        CommandKind::Hello.as_u32(),
        0,
        &want,
        STARTUP_TIMEOUT,
        || check_alive(agents).and_then(|()| interrupted()),
    )?;
    let pids: Vec<u32> = agents.iter().map(ChildProcess::pid).collect();
    let cpu_now = || -> u64 {
        std::iter::once(std::process::id())
            .chain(pids.iter().copied())
            .filter_map(cpu_time_ns)
            .sum()
    };
    // The frame: constants in every robot's slot, the topology of the scenario.
    let mut frame = FrameHeader {
        active_robots: scenario.robots.len() as u32,
        ..FrameHeader::default()
    };
    let mut entries = vec![RobotMeasurement::default(); side.capacity.robots as usize];
    for r in &scenario.robots {
        let leader = r.leader.unwrap_or(NO_ROBOT);
        entries[r.id as usize] = RobotMeasurement {
            active: 1,
            has_leader: u32::from(r.leader.is_some()),
            leader,
            next_leader: leader,
            x_m: 1.0,
            y_m: 2.0,
            theta_rad: 0.5,
            v_mps: 0.25,
            w_radps: 0.125,
            separation_m: 1.5,
            bearing_rad: 2.0,
            // No hellos in the bare row: nobody to name.
            ..RobotMeasurement::default()
        };
    }
    let mut latency = lockstep::bench::latency_histogram();
    let mut started = None;
    for k in 0..=last {
        if k == warmup {
            started = Some((Instant::now(), cpu_now()));
        }
        if k % INTERRUPT_CHECK == 0 && interrupts.count() > 0 {
            return Err(anyhow!("interrupted; no results written"));
        }
        frame.tick = k;
        frame.t_s = k as f64 * scenario.step;
        let published = Instant::now();
        side.publish(frame, &entries)?;
        side.collect(
            CommandKind::Voltages.as_u32(),
            k,
            &want,
            TICK_TIMEOUT,
            || check_alive(agents).and_then(|()| interrupted()),
        )?;
        if k >= warmup {
            latency.saturating_record((published.elapsed().as_nanos() as u64).max(1));
        }
    }
    let (wall_s, cpu_s) = started.map_or((0.0, 0.0), |(t0, c0)| {
        (
            t0.elapsed().as_secs_f64(),
            cpu_now().saturating_sub(c0) as f64 * 1e-9,
        )
    });
    Ok(BenchReport {
        warmup_ticks: warmup,
        ticks: (last + 1).saturating_sub(warmup),
        latency_ns: lockstep::bench::percentiles(&latency),
        wall_s,
        cpu_s,
    })
}

/// Flags of the hidden `bench-bare-agent` subcommand: one agent of the bare lockstep.
#[derive(Clone, Debug, clap::Args)]
pub struct BareAgentArgs {
    /// Simulation name of the run.
    #[arg(long, value_parser = bus_types::names::check_sim_name)]
    pub sim: String,
    /// Robot id.
    #[arg(long)]
    pub robot: u32,
    /// The robot's leader, if it follows one.
    #[arg(long)]
    pub leader: Option<u32>,
    /// Wait mode (resolved).
    #[arg(long)]
    pub wait: WaitMode,
}

/// One agent of the bare lockstep, on the agent runtime's [`Ports`]: each tick it reads the
/// frame, shares its slot's `v, w, theta`, reads its leader's share of the same tick, and
/// answers with a constant command of that tick. No controller; the frame's robots and
/// leaders are the scenario's all along, so there is no admission and no reassignment to
/// follow.
pub fn agent(args: &BareAgentArgs) -> anyhow::Result<()> {
    let robot = args.robot;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the SIGINT/SIGTERM handler")?;
    }
    let names = ServiceNames::new(&args.sim);
    let bus = Bus::new(names.clone(), &names.agent_node(robot))?;
    let ports = Ports::open(&bus, &[(robot, args.leader)], args.wait)?;
    let mut command = Command {
        robot,
        kind: CommandKind::Voltages.as_u32(),
        pid: std::process::id(),
        schema: SCHEMA_VERSION,
        u_r_v: 1.0,
        u_l_v: 1.0,
        heard_tick: bus_types::NO_TICK,
        ..Command::default()
    };
    // Hellos until the first frame, as the agent does until it is admitted.
    let mut admitted = [false];
    let mut frame = Frame::default();
    let result = (|| -> Result<(), End> {
        loop {
            ports.next_frame(&admitted, &stop, &mut frame)?;
            admitted = [true];
            if frame.flags & FRAME_STOP != 0 {
                return Err(End::Stopped);
            }
            let (k, slot) = (frame.tick, frame.entries[0]);
            // Share first: the followers need it for this same tick.
            ports.send_share(
                0,
                Share {
                    tick: k,
                    robot,
                    _pad: 0,
                    v_mps: slot.v_mps,
                    w_radps: slot.w_radps,
                    theta_rad: slot.theta_rad,
                    ..Share::default()
                },
            )?;
            let heard = match args.leader {
                Some(_) => Some(ports.leader_share(0, k, &stop)?),
                None => None,
            };
            command.tick = k;
            command.heard_tick = heard.map_or(bus_types::NO_TICK, |s| s.tick);
            ports.send_commands(&[command])?;
        }
    })();
    match result {
        Ok(()) | Err(End::Stopped) => Ok(()),
        Err(End::Failed(e)) => Err(e.context(format!("robot {robot}"))),
    }
}
