//! How processes wait for the next sample, and where they run.
//!
//! Measured on the 2-core VM this project targets (see BENCHMARKS.md): a blocking wake-up
//! across cores costs about 30 µs per hop (the idle vCPU halts and must be woken through the
//! hypervisor), one on the same core about 3 µs; polling the shared memory with `sched_yield`
//! between polls costs about 1 µs per hop and, unlike pure busy-polling, does not collapse when
//! processes outnumber cores (a yield hands the core to a process that has work). Hence:
//! `spin` and the `auto` default poll with yields; `block` sleeps on events and, while the
//! lockstep is small, keeps all its processes on one core.

use iceoryx2::port::listener::ListenerWaitError;
use std::str::FromStr;
use std::time::{Duration, Instant};

/// How one process waits; every process of one simulation uses the same mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Block on iceoryx2 events: every sample is followed by a notification. A wait first polls
    /// with yields for [`BLOCK_SPIN`] (a peer on the same core usually answers in that time, and
    /// a wake-up avoided is a context switch saved), then sleeps on the event: no CPU while
    /// waiting longer.
    Block,
    /// Poll the subscriber, yielding the CPU between polls; no notifications are sent. 100 % CPU
    /// on every core while running, also between paced ticks.
    Spin,
    /// Poll with yields for up to `budget_us` µs, then poll with short naps: as fast as `Spin`
    /// in a running lockstep, nearly idle while a run is paced or paused. No notifications.
    SpinNap {
        /// How long a wait polls with yields before it naps, in µs.
        budget_us: u32,
    },
}

/// How long a [`WaitMode::Block`] wait polls with yields before it sleeps (measured, 3 robots
/// on one core: 31 µs per tick without it, 11 µs with it, and half the CPU per tick).
pub const BLOCK_SPIN: Duration = Duration::from_micros(30);

/// The spin budget of [`WaitPolicy::Auto`] per process beyond each core: a process may wait its
/// turn on a shared core this long in a running lockstep, so the budget grows with the
/// oversubscription (measured: with 17 processes on 2 cores a 1 ms budget already naps in
/// busy ticks and costs 25 % on the median).
pub const SPIN_BUDGET_PER_SHARE: Duration = Duration::from_millis(1);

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
    /// [`WaitMode::SpinNap`] with a spin budget of [`SPIN_BUDGET_PER_SHARE`] times
    /// `ceil(processes / cores)`: polling with yields is the fastest lockstep at every size
    /// measured (1 to 64 robots on 2 cores), and the naps keep an idle or paced run off the CPU.
    Auto,
}

impl WaitPolicy {
    /// The mode for `processes` processes on `cores` cores.
    pub fn resolve(self, processes: usize, cores: usize) -> WaitMode {
        match self {
            Self::Fixed(m) => m,
            Self::Auto => {
                let shares = processes.div_ceil(cores.max(1)).max(1) as u32;
                WaitMode::SpinNap {
                    budget_us: SPIN_BUDGET_PER_SHARE.as_micros() as u32 * shares,
                }
            }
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

impl WaitMode {
    /// Whether waiting needs notifications (an event listener).
    pub fn notifies(self) -> bool {
        self == Self::Block
    }

    /// For spin-nap, how long a wait spins before it naps.
    pub fn spin_budget(self) -> Option<Duration> {
        match self {
            Self::SpinNap { budget_us } => Some(Duration::from_micros(budget_us.into())),
            _ => None,
        }
    }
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
            "auto" => Ok(Self::Auto),
            _ => match s.strip_prefix("spin-nap:").map(str::parse::<u32>) {
                Some(Ok(budget_us)) => Ok(Self::Fixed(WaitMode::SpinNap { budget_us })),
                _ => Err(format!(
                    "unknown wait policy `{s}` (known: block, spin, auto)"
                )),
            },
        }
    }
}

impl FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.parse::<WaitPolicy>()? {
            WaitPolicy::Fixed(m) => Ok(m),
            WaitPolicy::Auto => Err(
                "a process needs a resolved wait mode (block, spin or spin-nap:US), not auto"
                    .into(),
            ),
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Block => f.write_str("block"),
            Self::Spin => f.write_str("spin"),
            Self::SpinNap { budget_us } => write!(f, "spin-nap:{budget_us}"),
        }
    }
}

/// Waits for samples in one [`WaitMode`], waking on an event listener in block mode.
pub struct Waiter {
    mode: WaitMode,
    listener: Option<iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>>,
    /// The sleep between polls once the wait naps.
    nap: Duration,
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
        Self {
            mode,
            listener,
            nap: NAP,
        }
    }

    /// A waiter for what may take long and need not be seen at once (an agent's first frame,
    /// which comes once every robot of the run has said hello): it naps `nap` between polls
    /// from the start. A thousand processes that each spun through that wait took the cores
    /// from the orchestrator that was still starting them.
    pub fn patient(nap: Duration) -> Self {
        Self {
            mode: WaitMode::SpinNap { budget_us: 0 },
            listener: None,
            nap,
        }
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
                (WaitMode::Block, Some(_)) if start.elapsed() < BLOCK_SPIN => {
                    std::thread::yield_now();
                    continue;
                }
                (WaitMode::Block, Some(l)) => match l.timed_wait(|_| {}, IDLE_CHECK) {
                    // A signal (SIGTERM, SIGCONT after SIGSTOP) woke the sleep: the idle check
                    // below sees a stop request; anything else waits on.
                    Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                    Err(e) => return Err(listener_failed(format!("{e:?}"))),
                },
                _ if napping => std::thread::sleep(self.nap),
                _ => {
                    std::thread::yield_now();
                    spins = spins.wrapping_add(1);
                    if !spins.is_multiple_of(SPINS_PER_CHECK) {
                        continue;
                    }
                    // From the budget on, a spin-nap wait naps between polls.
                    if let WaitMode::SpinNap { budget_us } = self.mode {
                        napping = start.elapsed() >= Duration::from_micros(budget_us.into());
                    }
                }
            }
            if last_idle.elapsed() >= IDLE_CHECK {
                idle()?;
                last_idle = Instant::now();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_spins_longer_the_more_processes_share_a_core() {
        let budget = |p, c| WaitPolicy::Auto.resolve(p, c).spin_budget().unwrap();
        assert_eq!(budget(2, 2), Duration::from_millis(1));
        assert_eq!(budget(4, 2), Duration::from_millis(2));
        assert_eq!(budget(33, 2), Duration::from_millis(17));
    }

    #[test]
    fn modes_print_as_they_parse() {
        for m in [
            WaitMode::Block,
            WaitMode::Spin,
            WaitMode::SpinNap { budget_us: 250 },
        ] {
            assert_eq!(m.to_string().parse::<WaitMode>(), Ok(m));
        }
        assert!("auto".parse::<WaitMode>().is_err());
        assert!("fast"
            .parse::<WaitPolicy>()
            .unwrap_err()
            .contains("known: block, spin, auto"));
    }

    #[test]
    fn block_keeps_small_simulations_on_one_core() {
        assert_eq!(Placement::of(WaitMode::Block, 4), Placement::OneCore);
        assert_eq!(Placement::of(WaitMode::Block, 33), Placement::Spread);
        assert_eq!(Placement::of(WaitMode::Spin, 4), Placement::Spread);
    }
}
