//! Plant to orchestrator: membership changes as they take effect, where the run is, and a
//! benchmarked run's figures.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Plant to orchestrator: a change of membership, at a tick boundary.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantEvent")]
pub struct PlantEvent {
    /// An [`EventKind`](crate::codes::EventKind).
    pub kind: u32,
    /// The robot.
    pub robot: u32,
    /// The tick boundary.
    pub tick: u64,
    /// JOINED: its leader; RELINKED: the new leader; else [`NO_ROBOT`].
    pub leader: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
}

/// Plant to orchestrator: where the run is.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantStatus")]
pub struct PlantStatus {
    /// The tick being worked on (measurements published, commands awaited or done).
    pub tick: u64,
    /// A [`Phase`](crate::codes::Phase).
    pub phase: u32,
    /// For [`Phase::TimedOut`](crate::codes::Phase::TimedOut), the first robot that did not answer.
    pub robot: u32,
    /// Active robots.
    pub active_robots: u32,
    /// For a numerical fault ([`Phase::Failed`](crate::codes::Phase::Failed) at tick `tick`, robot `robot`): the quantity's
    /// code (`plant::Quantity::code`, 1 to 8); 0 for none.
    pub fault_quantity: u32,
    /// The faulty value.
    pub fault_value: f64,
    /// The bound it broke; NaN for a non-finite value.
    pub fault_bound: f64,
}

/// A benchmarked run's figures, over its timed ticks (warm-up excluded): the plant's per-tick
/// latency and the CPU time of every process of the run, for `orchestrator bench`. Written by
/// the plant as a small JSON file (`plant --bench-out FILE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Warm-up ticks run before timing started.
    pub warmup_ticks: u64,
    /// Ticks timed.
    pub ticks: u64,
    /// Per-tick latency from publishing tick k's measurements to holding every command of
    /// tick k, in ns: 50th, 90th, 99th, 99.9th percentile and maximum. No outlier is dropped.
    pub latency_ns: [u64; 5],
    /// Wall time of the timed ticks, in s.
    pub wall_s: f64,
    /// CPU time of every process of the run (the plant and all agents) over the timed ticks,
    /// in s.
    pub cpu_s: f64,
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = {
    use core::mem::size_of;
    assert!(size_of::<PlantEvent>() == 24);
    assert!(size_of::<PlantStatus>() == 40);
};
