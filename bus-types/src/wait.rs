//! How processes wait for the next sample.

use std::str::FromStr;

/// The wait policy of a simulation; every process of one simulation uses the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Block on iceoryx2 events: every sample is followed by a notification. Uses no CPU while
    /// waiting; each wake-up costs a few microseconds (a datagram and a scheduler round trip).
    Block,
    /// Poll the subscriber, yielding the CPU between polls; no notifications are sent. Lowest
    /// latency while processes fit the cores, 100 % CPU on every core.
    Spin,
}

/// The `--wait` flag: a mode, or `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitPolicy {
    /// Always this mode.
    Fixed(WaitMode),
    /// [`WaitMode::Spin`] when every process of the simulation has a core of its own, else
    /// [`WaitMode::Block`].
    Auto,
}

impl WaitPolicy {
    /// The mode for `processes` processes on `cores` cores.
    pub fn resolve(self, processes: usize, cores: usize) -> WaitMode {
        match self {
            Self::Fixed(m) => m,
            Self::Auto if processes <= cores => WaitMode::Spin,
            Self::Auto => WaitMode::Block,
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
            WaitPolicy::Auto => {
                Err("a process needs a resolved wait mode (block or spin), not auto".into())
            }
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Block => "block",
            Self::Spin => "spin",
        })
    }
}

/// Waits for samples in one [`WaitMode`], waking on an event listener in block mode.
pub struct Waiter {
    mode: WaitMode,
    listener: Option<iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>>,
}

/// How often a wait runs its idle check (stop requests, deadlines, liveness).
pub const IDLE_CHECK: std::time::Duration = std::time::Duration::from_millis(20);

impl Waiter {
    /// A waiter; block mode needs the listener of the event its samples are announced on.
    pub fn new(
        mode: WaitMode,
        listener: Option<iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>>,
    ) -> Self {
        assert!(
            mode == WaitMode::Spin || listener.is_some(),
            "block mode needs a listener"
        );
        Self { mode, listener }
    }

    /// The mode.
    pub fn mode(&self) -> WaitMode {
        self.mode
    }

    /// Calls `poll` until it yields a value. Between polls it yields the CPU (spin) or sleeps on
    /// the listener (block); at least every [`IDLE_CHECK`] without a value it calls `idle`, whose
    /// error ends the wait.
    pub fn wait<T, E>(
        &self,
        mut poll: impl FnMut() -> Result<Option<T>, E>,
        mut idle: impl FnMut() -> Result<(), E>,
        listener_failed: impl Fn(String) -> E,
    ) -> Result<T, E> {
        let mut last_idle = std::time::Instant::now();
        let mut spins: u32 = 0;
        loop {
            if let Some(v) = poll()? {
                return Ok(v);
            }
            match (&self.mode, &self.listener) {
                (WaitMode::Block, Some(l)) => {
                    l.timed_wait(|_| {}, IDLE_CHECK)
                        .map_err(|e| listener_failed(format!("{e:?}")))?;
                }
                _ => {
                    std::thread::yield_now();
                    spins = spins.wrapping_add(1);
                    if !spins.is_multiple_of(64) {
                        continue;
                    }
                }
            }
            if last_idle.elapsed() >= IDLE_CHECK {
                idle()?;
                last_idle = std::time::Instant::now();
            }
        }
    }
}
