//! How processes wait for the next sample, and where they run.
//!
//! Measured on the 2-core VM this project targets (see BENCHMARKS.md): a blocking wake-up
//! across cores costs about 30 µs per hop (the idle vCPU halts and must be woken through the
//! hypervisor), one on the same core about 3 µs; polling the shared memory with `sched_yield`
//! between polls costs about 1 µs per hop and, unlike pure busy-polling, does not collapse when
//! processes outnumber cores (a yield hands the core to a process that has work). Hence:
//! `spin` and the `auto` default poll with yields; `block` sleeps on events and, while the
//! lockstep is small, keeps all its processes on one core.

use std::str::FromStr;
use std::time::{Duration, Instant};

/// How one process waits; every process of one simulation uses the same mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Block on iceoryx2 events: every sample is followed by a notification. No CPU while
    /// waiting; each wake-up is a datagram and a scheduler round trip.
    Block,
    /// Poll the subscriber, yielding the CPU between polls; no notifications are sent. 100 % CPU
    /// on every core while running, also between paced ticks.
    Spin,
    /// Poll with yields for up to [`SPIN_BUDGET`], then poll with short naps: as fast as `Spin`
    /// in a running lockstep, nearly idle while a run is paced or paused. No notifications.
    SpinNap,
}

/// How long a [`WaitMode::SpinNap`] wait polls with yields before it naps.
pub const SPIN_BUDGET: Duration = Duration::from_millis(1);

/// The nap between polls of a [`WaitMode::SpinNap`] wait past its budget.
pub const NAP: Duration = Duration::from_micros(50);

/// Block mode keeps every process of a simulation on one core while they are at most this many
/// (measured: one core is faster up to 17 processes on 2 cores, slower at 33).
pub const BLOCK_ONE_CORE_MAX_PROCESSES: usize = 17;

/// The `--wait` flag: a mode, or `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitPolicy {
    /// Always this mode.
    Fixed(WaitMode),
    /// [`WaitMode::SpinNap`]: polling with yields is the fastest lockstep at every size measured
    /// (1 to 64 robots on 2 cores), and the naps keep an idle or paced run off the CPU.
    Auto,
}

impl WaitPolicy {
    /// The mode for `processes` processes on `cores` cores.
    pub fn resolve(self, _processes: usize, _cores: usize) -> WaitMode {
        match self {
            Self::Fixed(m) => m,
            Self::Auto => WaitMode::SpinNap,
        }
    }
}

/// Where the processes of a simulation run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// Wherever the scheduler puts them.
    Spread,
    /// All on one core: in block mode a wake-up is then a context switch, not a cross-core
    /// interrupt.
    OneCore,
}

impl Placement {
    /// The placement of `processes` processes waiting in `mode`.
    pub fn of(mode: WaitMode, processes: usize) -> Self {
        match mode {
            WaitMode::Block if processes <= BLOCK_ONE_CORE_MAX_PROCESSES => Self::OneCore,
            _ => Self::Spread,
        }
    }
}

impl FromStr for WaitPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "block" => Ok(Self::Fixed(WaitMode::Block)),
            "spin" => Ok(Self::Fixed(WaitMode::Spin)),
            "spin-nap" => Ok(Self::Fixed(WaitMode::SpinNap)),
            "auto" => Ok(Self::Auto),
            _ => Err(format!(
                "unknown wait policy `{s}` (known: block, spin, auto)"
            )),
        }
    }
}

impl FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.parse::<WaitPolicy>()? {
            WaitPolicy::Fixed(m) => Ok(m),
            WaitPolicy::Auto => Err(
                "a process needs a resolved wait mode (block, spin or spin-nap), not auto".into(),
            ),
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Block => "block",
            Self::Spin => "spin",
            Self::SpinNap => "spin-nap",
        })
    }
}

/// Waits for samples in one [`WaitMode`], waking on an event listener in block mode.
pub struct Waiter {
    mode: WaitMode,
    listener: Option<iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>>,
}

/// How often a wait runs its idle check (stop requests, deadlines, liveness).
pub const IDLE_CHECK: Duration = Duration::from_millis(20);

/// Yields between two clock reads while spinning.
const SPINS_PER_CHECK: u32 = 64;

impl Waiter {
    /// A waiter; block mode needs the listener of the event its samples are announced on.
    pub fn new(
        mode: WaitMode,
        listener: Option<iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>>,
    ) -> Self {
        assert!(
            mode != WaitMode::Block || listener.is_some(),
            "block mode needs a listener"
        );
        Self { mode, listener }
    }

    /// The mode.
    pub fn mode(&self) -> WaitMode {
        self.mode
    }

    /// Calls `poll` until it yields a value. Between polls it yields the CPU (spin), naps
    /// (spin-nap past its budget) or sleeps on the listener (block); at least every
    /// [`IDLE_CHECK`] without a value it calls `idle`, whose error ends the wait.
    pub fn wait<T, E>(
        &self,
        mut poll: impl FnMut() -> Result<Option<T>, E>,
        mut idle: impl FnMut() -> Result<(), E>,
        listener_failed: impl Fn(String) -> E,
    ) -> Result<T, E> {
        let start = Instant::now();
        let mut last_idle = start;
        let mut spins: u32 = 0;
        let mut napping = false;
        loop {
            if let Some(v) = poll()? {
                return Ok(v);
            }
            match (self.mode, &self.listener) {
                (WaitMode::Block, Some(l)) => {
                    l.timed_wait(|_| {}, IDLE_CHECK)
                        .map_err(|e| listener_failed(format!("{e:?}")))?;
                }
                _ if napping => std::thread::sleep(NAP),
                _ => {
                    std::thread::yield_now();
                    spins = spins.wrapping_add(1);
                    if !spins.is_multiple_of(SPINS_PER_CHECK) {
                        continue;
                    }
                    // From the budget on, a spin-nap wait naps between polls.
                    napping = self.mode == WaitMode::SpinNap && start.elapsed() >= SPIN_BUDGET;
                }
            }
            if last_idle.elapsed() >= IDLE_CHECK {
                idle()?;
                last_idle = Instant::now();
            }
        }
    }
}
