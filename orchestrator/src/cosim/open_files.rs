//! The open files a co-simulation needs, checked before anything starts.
//!
//! iceoryx2 keeps files open for every service and port a process holds (a service's static
//! config and its dynamic segment, each port's data segment and tag). The share services are
//! one per robot (docs/protocol.md), so the orchestrator, which holds them all, and an agent
//! process that runs a group hold files in proportion to their robots, and a large run meets
//! the limit of open files a process may have (`ulimit -n`). Past it, iceoryx2 says only
//! `InternalFailure`. So `spawn` counts first: it raises its soft limit towards the hard one
//! when the run needs more (its children inherit it; the soft limit of 1024 some systems keep
//! is for programs that use `select`, and programs that need more are expected to raise it
//! themselves), and it refuses a run past the hard limit with what would fit. The processes it
//! starts inherit none of its files ([`bus_types::close_inherited_files_on_exec`]): the plant
//! holds about 60 whatever the run's size.

/// Files the orchestrator holds per robot: the robot's share service and its event service,
/// each a static config file and a dynamic segment (16,045 measured at 4,000 robots).
pub const ORCHESTRATOR_PER_ROBOT: u64 = 4;

/// Files an agent process holds per robot it runs: the robot's share services, its publisher
/// and notifier, its leader's subscription and iceoryx2's port tags (measured at 4,000 robots
/// in groups of 1,000: 7,530 in the group whose leaders are its own, 10,535 to 11,536 in the
/// others).
pub const AGENT_PER_ROBOT: u64 = 12;

/// Files any of them holds beside its robots': the run's other services, logs, the standard
/// streams, with room for joins and tools.
pub const BESIDE: u64 = 256;

/// The open files the busiest process of a run of `robots` robots needs, whose largest agent
/// process runs `largest_group` robots, and which process that is.
fn need(robots: usize, largest_group: usize) -> (u64, String) {
    let robots = robots as u64;
    let group = largest_group as u64;
    [
        (
            ORCHESTRATOR_PER_ROBOT * robots + BESIDE,
            format!(
                "the orchestrator ({ORCHESTRATOR_PER_ROBOT} a robot: each robot's share services)"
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
    .expect("two processes")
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

/// Makes room for a run of `robots` robots whose largest agent process runs `largest_group`:
/// raises this process's soft limit of open files (its children inherit it) when the run
/// needs more, up to the hard limit. A run past the hard limit is refused, saying which
/// process would run out, how many robots fit, and how to raise the limit.
pub fn make_room(robots: usize, largest_group: usize) -> Result<(), String> {
    let (needed, who) = need(robots, largest_group);
    let Ok((soft, hard)) = limits() else {
        // No limit to read: nothing to check against.
        return Ok(());
    };
    if needed <= soft {
        return Ok(());
    }
    if needed <= hard {
        let l = libc::rlimit {
            rlim_cur: needed.max(soft),
            rlim_max: hard,
        };
        // SAFETY: setrlimit reads the struct it is given.
        if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &l) } == 0 {
            return Ok(());
        }
    }
    let fit_robots = hard.saturating_sub(BESIDE) / ORCHESTRATOR_PER_ROBOT;
    let fit_group = hard.saturating_sub(BESIDE) / AGENT_PER_ROBOT;
    let groups = match fit_group {
        0 => String::new(),
        k => format!(", at most {k} to an agent process (--robots-per-agent)"),
    };
    Err(format!(
        "a run of {robots} robots needs about {needed} open files in {who}, more than this system lets a process open (ulimit -n: soft limit {soft}, hard limit {hard}). Here a run holds at most {fit_robots} robots{groups}; or raise the hard limit (`ulimit -Hn` as root, `LimitNOFILE=` of a systemd unit, /etc/security/limits.conf)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_busiest_process_is_named() {
        assert_eq!(need(4000, 1).0, 4 * 4000 + BESIDE);
        assert!(need(4000, 1).1.starts_with("the orchestrator"));
        assert_eq!(need(1000, 1000).0, 12 * 1000 + BESIDE);
        assert!(need(1000, 1000)
            .1
            .starts_with("its agent process of 1000 robots"));
    }

    #[test]
    fn a_small_run_needs_no_more_than_any_system_gives() {
        assert!(make_room(3, 1).is_ok());
        let (soft, _) = limits().unwrap();
        assert!(need(3, 1).0 <= soft.max(1024));
    }
}
