//! The processes of a co-simulation, read from /proc, and the seeded randomness of the fault
//! tests that pick among them.

use std::path::Path;

use crate::read;

/// `(pid, command name)` of every process whose parent is `parent`.
pub fn children_of(parent: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let comm = stat[open + 1..close].to_string();
        let ppid = stat[close + 2..]
            .split(' ')
            .nth(1)
            .and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) {
            out.push((pid, comm));
        }
    }
    out
}

/// Whether process `pid` exists (and is not a zombie).
pub fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

/// Whether process `pid` is asleep in a timed sleep (`std::thread::sleep`, as a paced run sleeps
/// between its ticks, in slices): its kernel wait channel is a nanosleep. Where the kernel hides
/// wait channels (`/proc/PID/wchan` reads `0`), whether it is asleep at all.
pub fn in_timed_sleep(pid: u32) -> bool {
    let Ok(wchan) = std::fs::read_to_string(format!("/proc/{pid}/wchan")) else {
        return false;
    };
    if wchan.contains("nanosleep") {
        return true;
    }
    wchan.trim() == "0"
        && std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
            stat.rsplit(')')
                .next()
                .unwrap_or("")
                .trim_start()
                .starts_with('S')
        })
}

/// How many TCP connections to the local `port` are established now (the server's ends, from
/// `/proc/net/tcp` and `tcp6`): whether a browser has a page of a server open.
pub fn connections_to(port: u16) -> usize {
    let mut n = 0;
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        // sl local_address rem_address st ...: the addresses are HEX_IP:HEX_PORT, state 01 is
        // ESTABLISHED.
        n += text
            .lines()
            .skip(1)
            .filter(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                f.len() > 3
                    && f[3] == "01"
                    && f[1]
                        .rsplit(':')
                        .next()
                        .and_then(|p| u16::from_str_radix(p, 16).ok())
                        == Some(port)
            })
            .count();
    }
    n
}

/// The pid of robot `robot`'s agent among `kids`: its command line names it.
pub fn agent_of(kids: &[(u32, String)], robot: u32) -> u32 {
    let flag = format!("--robot\u{0}{robot}\u{0}");
    kids.iter()
        .map(|(p, _)| *p)
        .find(|p| read(Path::new(&format!("/proc/{p}/cmdline"))).contains(&flag))
        .unwrap_or_else(|| panic!("no agent of robot {robot} among {kids:?}"))
}

/// A seeded random generator for a fault-injection test: the seed comes from `FAULT_SEED` or
/// the clock, and is printed so that a failing run can be repeated.
pub fn fault_rng(test: &str) -> fastrand::Rng {
    let seed = std::env::var("FAULT_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        });
    eprintln!("{test}: fault-injection seed {seed} (repeat with FAULT_SEED={seed})");
    fastrand::Rng::with_seed(seed)
}

/// What process `pid` holds in memory now and at most so far, `(VmRSS, VmHWM)` in KiB, from
/// `/proc/PID/status`.
pub fn memory_kib(pid: u32) -> (u64, u64) {
    let status = read(Path::new(&format!("/proc/{pid}/status")));
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .unwrap_or_else(|| panic!("no {name} in /proc/{pid}/status:\n{status}"))
    };
    (field("VmRSS:"), field("VmHWM:"))
}
