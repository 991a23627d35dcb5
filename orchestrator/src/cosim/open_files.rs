//! The open files a co-simulation needs, checked before anything starts.
//!
//! iceoryx2 keeps files open for every service and port a process holds (a service's static
//! config and its dynamic segment, each port's data segment and tag, each connection). The
//! share services are one per robot (docs/protocol.md), so an agent process that runs a group
//! holds files in proportion to its robots, the plant in proportion to the agent processes
//! (a connection to each one's commands), and the orchestrator in proportion to the robots
//! whose agents are starting (it holds each robot's share services from just before its agent
//! starts until that agent holds them, [`crate::cosim::simbus::SimBus::release_held_shares`]).
//! A large run meets the limit of open files a process may have (`ulimit -n`); past it,
//! iceoryx2 says only `InternalFailure`. So `spawn` counts first: it raises its soft limit
//! towards the hard one when the run needs more (its children inherit it; the soft limit of
//! 1024 some systems keep is for programs that use `select`, and programs that need more are
//! expected to raise it themselves), and it refuses a run past the hard limit with what would
//! fit. The processes it starts inherit none of its files
//! ([`bus_types::close_inherited_files_on_exec`]).

/// Files the orchestrator holds per robot whose share services it holds: the robot's share
/// service and its event service, each a static config file and a dynamic segment (16,045
/// measured holding 4,000 robots').
pub const ORCHESTRATOR_PER_ROBOT: u64 = 4;

/// Files the plant holds per agent process (1,242 measured at 400 robots one process each,
/// 58 at 4,000 in groups of 1,000).
pub const PLANT_PER_PROCESS: u64 = 3;

/// Files an agent process holds per robot it runs: the robot's share services, its publisher
/// and notifier, its leader's subscription and iceoryx2's port tags (measured at 4,000 robots
/// in groups of 1,000: 7,530 in the group whose leaders are its own, 10,535 to 11,536 in the
/// others).
pub const AGENT_PER_ROBOT: u64 = 12;

/// Files any of them holds beside its robots': the run's other services, logs, the standard
/// streams, with room for joins and tools.
pub const BESIDE: u64 = 256;

/// What a run's open files depend on.
#[derive(Debug, Clone, Copy)]
pub struct RunShape {
    /// Robots of the run.
    pub robots: usize,
    /// Processes whose commands the plant reads: the agent processes here, the bridges to
    /// other hosts, and one for the plant's own.
    pub processes: usize,
    /// Robots of the largest agent process here.
    pub largest_group: usize,
    /// Robots started elsewhere (on other hosts, or by hand): their share services are held
    /// from the start, with their leaders'.
    pub elsewhere: usize,
}

impl RunShape {
    /// The most robots whose share services the orchestrator holds at once: those started
    /// elsewhere and one agent process's, each with a leader.
    fn shares_held(&self) -> u64 {
        (2 * (self.elsewhere + self.largest_group)).min(self.robots) as u64
    }

    /// The open files the busiest process of the run needs, and which process that is.
    fn need(&self) -> (u64, String) {
        let group = self.largest_group as u64;
        [
            (
                ORCHESTRATOR_PER_ROBOT * self.shares_held() + BESIDE,
                format!(
                    "the orchestrator ({ORCHESTRATOR_PER_ROBOT} a robot whose agent is starting: its share services)"
                ),
            ),
            (
                PLANT_PER_PROCESS * self.processes as u64 + BESIDE,
                format!(
                    "the plant ({PLANT_PER_PROCESS} an agent process: its commands)"
                ),
            ),
            (
                AGENT_PER_ROBOT * group + BESIDE,
                format!(
                    "its agent process of {group} robots ({AGENT_PER_ROBOT} a robot it runs: their share services and ports)"
                ),
            ),
        ]
        .into_iter()
        .max_by_key(|(n, _)| *n)
        .expect("three processes")
    }
}

/// The soft and hard limits of open files of this process.
fn limits() -> std::io::Result<(u64, u64)> {
    let mut l = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given.
    match unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut l) } {
        0 => Ok((l.rlim_cur, l.rlim_max)),
        _ => Err(std::io::Error::last_os_error()),
    }
}

/// Makes room for a run of `shape`: raises this process's soft limit of open files (its
/// children inherit it) when the run needs more, up to the hard limit, and to room for every
/// robot's share services at once where the hard limit allows (then the orchestrator never
/// waits for an agent to take its shares before it starts the next). A run past the hard limit
/// is refused, saying which process would run out, what fits, and how to raise the limit.
pub fn make_room(shape: RunShape) -> Result<(), String> {
    let (needed, who) = shape.need();
    let Ok((soft, hard)) = limits() else {
        // No limit to read: nothing to check against.
        return Ok(());
    };
    // Room for every robot's share services at once where the hard limit allows it.
    let wanted = needed
        .max(ORCHESTRATOR_PER_ROBOT * shape.robots as u64 + BESIDE)
        .min(hard);
    let raised = || {
        let l = libc::rlimit {
            rlim_cur: wanted,
            rlim_max: hard,
        };
        // SAFETY: setrlimit reads the struct it is given.
        unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &l) == 0 }
    };
    if needed <= hard && (wanted <= soft || raised() || needed <= soft) {
        return Ok(());
    }
    let room = hard.saturating_sub(BESIDE);
    let robots = shape.robots;
    Err(format!(
        "a run of {robots} robots needs about {needed} open files in {who}, more than this system lets a process open (ulimit -n: soft limit {soft}, hard limit {hard}). Here a run holds at most {} agent processes, at most {} robots to an agent process (--robots-per-agent); or raise the hard limit (`ulimit -Hn` as root, `LimitNOFILE=` of a systemd unit, /etc/security/limits.conf)",
        room / PLANT_PER_PROCESS,
        room / AGENT_PER_ROBOT
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(robots: usize, processes: usize, largest_group: usize) -> RunShape {
        RunShape {
            robots,
            processes,
            largest_group,
            elsewhere: 0,
        }
    }

    #[test]
    fn the_busiest_process_is_named() {
        let one_each = shape(4000, 4000, 1).need();
        assert_eq!(one_each.0, 3 * 4000 + BESIDE);
        assert!(one_each.1.starts_with("the plant"));
        let groups = shape(10_000, 10, 1000).need();
        assert_eq!(groups.0, 12 * 1000 + BESIDE);
        assert!(groups.1.starts_with("its agent process of 1000 robots"));
        let remote = RunShape {
            elsewhere: 3000,
            ..shape(4000, 2, 1000)
        }
        .need();
        assert_eq!(remote.0, 4 * 4000 + BESIDE);
        assert!(remote.1.starts_with("the orchestrator"));
    }

    #[test]
    fn a_small_run_needs_no_more_than_any_system_gives() {
        assert!(make_room(shape(3, 3, 1)).is_ok());
        let (soft, _) = limits().unwrap();
        assert!(shape(3, 3, 1).need().0 <= soft.max(1024));
    }
}
