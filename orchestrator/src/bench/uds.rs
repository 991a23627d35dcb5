//! The Unix-domain-socket baseline: the same tick core ([`lockstep::TickCore`] on the plant side,
//! [`lockstep::Agent`] in each agent), with every sample a `write`/`read` on a stream socket
//! instead of an iceoryx2 sample.
//!
//! Fair by construction: one socket per agent to the plant and one per leader-follower link
//! (as the iceoryx2 share services), fixed-size messages written from and read into stack
//! buffers (no allocation per message), and the same wait policies: `spin` is a non-blocking
//! read with `sched_yield` between attempts, `spin-nap` the same with naps past its budget, and
//! `block` polls with yields for `BLOCK_SPIN`, then sleeps in poll(2), keeping every process on
//! one core while they are few, like the iceoryx2 lockstep. The plant side runs in the bench
//! process (a separate process from the agents, as the iceoryx2 plant is), writes the same
//! trajectory.csv and adaptation.csv, and is timed the same way: from its first frame write to
//! its last command read.

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::Command as Process;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _};
use bus_types::wait::{WaitMode, BLOCK_SPIN, NAP};
use bus_types::BenchReport;
use bus_types::{Command, RobotMeasurement, Share};
use lockstep::bench::cpu_time_ns;
use lockstep::{Agent, TickCore, TickRows};
use scenario::{build_controller, Scenario};

use crate::cosim::children::{describe, ChildProcess, Role};
use crate::interrupt::Interrupts;

/// One robot's message on its socket: the tick and its entry of the measurement frame.
#[derive(Clone, Copy, Default)]
#[repr(C)]
struct EntryMessage {
    tick: u64,
    entry: RobotMeasurement,
}

/// `tick` of the frame that ends the run.
const STOP_TICK: u64 = u64::MAX;

/// Longest wait for every agent to connect.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

/// Longest wait for one tick's commands.
const TICK_TIMEOUT: Duration = Duration::from_secs(10);

/// Pauses of a wait for commands between two looks at the clock and the interrupts.
const PAUSES_PER_CHECK: u32 = 64;

/// Plain `#[repr(C)]` messages of integers and floats only, read and written as bytes.
trait Wire: Copy + Default {}
impl Wire for EntryMessage {}
impl Wire for Command {}
impl Wire for Share {}

fn as_bytes<T: Wire>(v: &T) -> &[u8] {
    // SAFETY: T is repr(C) plain data without padding-dependent invariants; any byte pattern
    // read back is a valid value of its integer and float fields.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

fn as_bytes_mut<T: Wire>(v: &mut T) -> &mut [u8] {
    // SAFETY: as in `as_bytes`.
    unsafe { std::slice::from_raw_parts_mut((v as *mut T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// A socket read in one wait mode.
struct Socket {
    s: UnixStream,
    mode: WaitMode,
}

impl Socket {
    fn new(s: UnixStream, mode: WaitMode) -> anyhow::Result<Self> {
        // Always non-blocking: block mode sleeps in poll(2) once its spin is over.
        s.set_nonblocking(true)?;
        Ok(Self { s, mode })
    }

    fn fd(&self) -> std::os::fd::RawFd {
        std::os::fd::AsRawFd::as_raw_fd(&self.s)
    }

    fn send<T: Wire>(&mut self, v: &T) -> anyhow::Result<()> {
        let mut buf = as_bytes(v);
        while !buf.is_empty() {
            match self.s.write(buf) {
                Ok(0) => return Err(anyhow!("the peer closed its socket")),
                Ok(n) => buf = &buf[n..],
                Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::yield_now(),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    }

    /// Reads some bytes into `buf[*got..]`; returns whether the message is complete.
    fn poll_into(&mut self, buf: &mut [u8], got: &mut usize) -> anyhow::Result<bool> {
        match self.s.read(&mut buf[*got..]) {
            Ok(0) => Err(anyhow!("the peer closed its socket")),
            Ok(n) => {
                *got += n;
                Ok(*got == buf.len())
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted => {
                Ok(false)
            }
            Err(e) => Err(e.into()),
        }
    }

    fn recv<T: Wire>(&mut self) -> anyhow::Result<T> {
        let mut v = T::default();
        let mut got = 0;
        let mut backoff = Backoff::new(self.mode);
        loop {
            if self.poll_into(as_bytes_mut(&mut v), &mut got)? {
                return Ok(v);
            }
            backoff.pause(&[self.fd()]);
        }
    }
}

/// What happens between two polls of one wait, as in [`bus_types::wait::Waiter`]: yields;
/// then, for a spin-nap wait past its budget, naps (the clock is read every 64 polls); for a
/// block wait past [`BLOCK_SPIN`], sleeps in poll(2) until a socket is readable.
struct Backoff {
    mode: WaitMode,
    budget: Option<Duration>,
    start: Instant,
    spins: u32,
    napping: bool,
}

impl Backoff {
    fn new(mode: WaitMode) -> Self {
        Self {
            mode,
            budget: mode.spin_budget(),
            start: Instant::now(),
            spins: 0,
            napping: false,
        }
    }

    fn pause(&mut self, fds: &[std::os::fd::RawFd]) {
        if self.mode == WaitMode::Block && self.start.elapsed() >= BLOCK_SPIN {
            let mut polls: Vec<libc::pollfd> = fds
                .iter()
                .map(|&fd| libc::pollfd {
                    fd,
                    events: libc::POLLIN,
                    revents: 0,
                })
                .collect();
            let n = polls.len();
            // SAFETY: `polls[..n]` is a valid array of pollfd for the duration of the call.
            unsafe {
                libc::poll(polls.as_mut_ptr(), n as libc::nfds_t, 20);
            }
            return;
        }
        if self.napping {
            std::thread::sleep(NAP);
            return;
        }
        std::thread::yield_now();
        self.spins = self.spins.wrapping_add(1);
        if self.spins.is_multiple_of(64) {
            self.napping = self.budget.is_some_and(|b| self.start.elapsed() >= b);
        }
    }
}

fn sock(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.sock"))
}

/// Runs one benchmark of the socket lockstep; returns the plant's report. Ctrl-C or SIGTERM
/// (`interrupts`), an agent that does not connect within [`STARTUP_TIMEOUT`] or does not answer
/// a tick within [`TICK_TIMEOUT`] ends it.
#[allow(clippy::too_many_arguments)]
pub fn run(
    scenario: &Scenario,
    scenario_file: &Path,
    dir: &Path,
    mode: WaitMode,
    cpu: Option<usize>,
    warmup: u64,
    exe: &Path,
    interrupts: &Interrupts,
) -> anyhow::Result<BenchReport> {
    let listener =
        UnixListener::bind(sock(dir, "plant")).context("cannot bind the plant socket")?;
    // Accepted without blocking, so that the wait looks at the interrupts and the children.
    listener
        .set_nonblocking(true)
        .context("cannot make the plant socket non-blocking")?;
    let mut children = Vec::new();
    for r in &scenario.robots {
        let mut c = Process::new(exe);
        c.arg("bench-uds-agent")
            .arg("--dir")
            .arg(dir)
            .arg("--scenario")
            .arg(scenario_file)
            .arg("--robot")
            .arg(r.id.to_string())
            .arg("--wait")
            .arg(mode.to_string());
        children.push(ChildProcess::spawn(Role::Robot(r.id), c, cpu)?);
    }
    let pids: Vec<u32> = children.iter().map(ChildProcess::pid).collect();
    let mut links: Vec<(u32, Socket)> = Vec::new();
    let started = Instant::now();
    for _ in &scenario.robots {
        let mut s = loop {
            match listener.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => return Err(e).context("an agent did not connect"),
            }
            if interrupts.count() > 0 {
                return Err(anyhow!("interrupted; no results written"));
            }
            for c in &mut children {
                if let Some(st) = c.poll() {
                    return Err(anyhow!("{} (pid {}) {}", c.role, c.pid(), describe(st)));
                }
            }
            if started.elapsed() > STARTUP_TIMEOUT {
                return Err(anyhow!(
                    "an agent did not connect within {STARTUP_TIMEOUT:?}"
                ));
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        s.set_nonblocking(false)?;
        let mut id = [0u8; 4];
        s.read_exact(&mut id)?;
        links.push((u32::from_le_bytes(id), Socket::new(s, mode)?));
    }
    links.sort_by_key(|(id, _)| *id);

    let mut core = TickCore::new(
        &scenario.plant_config(),
        crate::run_config::default_capacity(scenario).robots,
    );
    if scenario.last_tick().is_none() {
        return Err(anyhow!("a benchmark needs a finite duration"));
    }
    let mut log = crate::setup::OutDir::create(dir)?.run_log(false, false)?;
    let mut latency = lockstep::bench::latency_histogram();
    let n = links.len();
    let mut bufs = vec![Command::default(); n];
    let mut got = vec![0usize; n];
    let mut fds = Vec::with_capacity(n);
    let mut rows = TickRows::default();
    let mut pending = Vec::with_capacity(n);
    let mut pending_done = 0usize;
    let cpu_now = || -> u64 {
        std::iter::once(std::process::id())
            .chain(pids.iter().copied())
            .filter_map(cpu_time_ns)
            .sum()
    };
    let mut started = None;
    loop {
        let k = core.tick();
        if k == warmup {
            started = Some((Instant::now(), cpu_now()));
        }
        let t0 = Instant::now();
        let measured = core.measure()?;
        for ((id, link), m) in links.iter_mut().zip(measured) {
            debug_assert_eq!(*id, m.robot);
            link.send(&EntryMessage {
                tick: k,
                entry: m.into(),
            })?;
        }
        // Every command of tick k: polls across all sockets (sleeping in poll(2) in block mode).
        got.iter_mut().for_each(|g| *g = 0);
        let mut missing = n;
        let mut backoff = Backoff::new(mode);
        let size = std::mem::size_of::<Command>();
        let mut pauses = 0u32;
        while missing > 0 {
            for (i, (_, link)) in links.iter_mut().enumerate() {
                if got[i] < size && link.poll_into(as_bytes_mut(&mut bufs[i]), &mut got[i])? {
                    missing -= 1;
                }
            }
            if missing > 0 {
                // As the iceoryx2 plant: use the wait to format one row of the previous tick.
                if let Some((row, nn)) = pending.get(pending_done) {
                    log.push(row, nn, None)?;
                    pending_done += 1;
                    continue;
                }
                fds.clear();
                fds.extend(
                    links
                        .iter()
                        .zip(&got)
                        .filter(|(_, g)| **g < size)
                        .map(|((_, l), _)| l.fd()),
                );
                backoff.pause(&fds);
                pauses = pauses.wrapping_add(1);
                if pauses.is_multiple_of(PAUSES_PER_CHECK) {
                    if interrupts.count() > 0 {
                        return Err(anyhow!("interrupted; no results written"));
                    }
                    if t0.elapsed() > TICK_TIMEOUT {
                        return Err(anyhow!(
                            "{missing} agent(s) sent no command for tick {k} within {TICK_TIMEOUT:?}"
                        ));
                    }
                }
            }
        }
        if k >= warmup {
            latency.saturating_record((t0.elapsed().as_nanos() as u64).max(1));
        }
        for c in &bufs {
            core.accept(lockstep::Command::from(c), c.pid)
                .map_err(|e| anyhow!("robot {}: {e}", c.robot))?;
        }
        for (row, nn) in &pending[pending_done..] {
            log.push(row, nn, None)?;
        }
        pending.clear();
        pending_done = 0;
        let more = core.finish(&mut rows)?;
        pending.extend(rows.iter().map(|(row, nn, _)| (*row, *nn)));
        rows.clear();
        if !more {
            break;
        }
    }
    for (row, nn) in &pending[pending_done..] {
        log.push(row, nn, None)?;
    }
    let last = core.tick();
    let (wall_s, cpu_s) = started.map_or((0.0, 0.0), |(t0, c0)| {
        (
            t0.elapsed().as_secs_f64(),
            cpu_now().saturating_sub(c0) as f64 * 1e-9,
        )
    });
    log.finish()?;
    for (_, link) in &mut links {
        let _ = link.send(&EntryMessage {
            tick: STOP_TICK,
            entry: RobotMeasurement::default(),
        });
    }
    for c in &mut children {
        c.wait_for(Duration::from_secs(3));
        c.shutdown(Duration::from_secs(1));
    }
    Ok(BenchReport {
        warmup_ticks: warmup,
        ticks: last + 1 - warmup,
        latency_ns: lockstep::bench::percentiles(&latency),
        wall_s,
        cpu_s,
    })
}

/// Flags of the hidden `bench-uds-agent` subcommand: one agent of the socket baseline.
#[derive(Clone, Debug, clap::Args)]
pub struct UdsAgentArgs {
    /// Directory of the sockets.
    #[arg(long)]
    pub dir: PathBuf,
    /// Scenario file.
    #[arg(long)]
    pub scenario: String,
    /// Robot id.
    #[arg(long)]
    pub robot: u32,
    /// Wait mode.
    #[arg(long)]
    pub wait: WaitMode,
}

/// One agent of the socket baseline: the same controller code as the `agent` process.
pub fn agent(args: &UdsAgentArgs) -> anyhow::Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let spec = scenario
        .robot(args.robot)
        .ok_or_else(|| anyhow!("no robot {}", args.robot))?
        .clone();
    let mode = args.wait;
    let pid = std::process::id();
    let mut agent = Agent::new(spec.id, build_controller(&scenario, &spec), scenario.link);
    // Links: bind for the followers, connect to the leader, accept the followers, then the plant.
    let me = UnixListener::bind(sock(&args.dir, &format!("robot-{}", args.robot)))?;
    let mut leader = match spec.leader {
        Some(l) => {
            let path = sock(&args.dir, &format!("robot-{l}"));
            let start = Instant::now();
            let s = loop {
                match UnixStream::connect(&path) {
                    Ok(s) => break s,
                    Err(_) if start.elapsed() < Duration::from_secs(10) => {
                        std::thread::sleep(Duration::from_millis(1))
                    }
                    Err(e) => return Err(anyhow!("cannot reach robot {l}: {e}")),
                }
            };
            Some(Socket::new(s, mode)?)
        }
        None => None,
    };
    let mut followers = Vec::new();
    for _ in scenario.followers_of(args.robot) {
        let (s, _) = me.accept()?;
        followers.push(Socket::new(s, mode)?);
    }
    let mut plant = UnixStream::connect(sock(&args.dir, "plant"))?;
    plant.write_all(&args.robot.to_le_bytes())?;
    let mut plant = Socket::new(plant, mode)?;
    loop {
        let f: EntryMessage = plant.recv()?;
        if f.tick == STOP_TICK {
            return Ok(());
        }
        let m = lockstep::RobotMeasurement::from_wire(args.robot, &f.entry);
        let share = lockstep::wire::share_to_wire(f.tick, args.robot, &agent.share(f.tick, &m));
        for link in &mut followers {
            link.send(&share)?;
        }
        let leader_share = match &mut leader {
            Some(l) => Some(lockstep::wire::share_from_wire(&l.recv::<Share>()?)),
            None => None,
        };
        let t = f.tick as f64 * scenario.step;
        let command = agent.step(f.tick, t, &m, leader_share)?;
        plant.send(&command.to_wire(pid))?;
    }
}
