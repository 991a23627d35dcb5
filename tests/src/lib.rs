//! Helpers of the integration tests: in-process runs, and the real binaries driven as a user
//! would, every command printed and its output shown when it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod gate;
mod wait;

pub use gate::{exclusive, Exclusive};
pub use wait::wait_until;

use agents::Scenario;
use orchestrator::reference_run::ReferenceRun;
use plant::log::TrajectoryRow;

/// Every row of a scenario run in this process, optionally shortened to `duration` s.
pub fn reference_rows(scenario: &str, duration: Option<f64>) -> Vec<TrajectoryRow> {
    let mut s = Scenario::load(scenario).expect("built-in scenario loads");
    if let Some(d) = duration {
        s.duration = d;
    }
    let mut run = ReferenceRun::new(&s);
    let mut rows = Vec::new();
    while run.step(&mut rows).expect("controllers step") {}
    rows
}

/// Every row of a reference run configured by `simulate` flags (without `--out`).
pub fn reference_rows_of(flags: &[&str]) -> Vec<TrajectoryRow> {
    use clap::Parser as _;
    let mut argv = vec!["orchestrator", "simulate"];
    argv.extend(flags);
    let cli = orchestrator::cli::Cli::try_parse_from(argv).expect("valid simulate flags");
    let orchestrator::cli::Command::Simulate(args) = cli.command else {
        unreachable!()
    };
    let s = args.scenario.resolve().expect("scenario resolves");
    let mut run = ReferenceRun::new(&s);
    let mut rows = Vec::new();
    while run.step(&mut rows).expect("controllers step") {}
    rows
}

/// Directory holding the workspace's binaries (`target/debug` or `target/release`): the test
/// executable lives in its `deps/` subfolder.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir");
    deps.parent().expect("profile dir").to_path_buf()
}

/// Path of a workspace binary; panics with a hint when it was not built.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: build the workspace first (cargo build --workspace, or run the tests with cargo test --workspace)",
        p.display()
    );
    p
}

/// A fresh, empty scratch directory for one test, under the target directory.
pub fn scratch_dir(test: &str) -> PathBuf {
    let d = bin_dir().join("test-scratch").join(test);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// Runs `orchestrator` with `args`, printing the command; returns its output.
pub fn orchestrator(args: &[&str]) -> Output {
    run(Command::new(bin("orchestrator")).args(args))
}

/// Runs a command, printing it and, afterwards, everything it wrote.
pub fn run(cmd: &mut Command) -> Output {
    let _turn = gate::shared();
    eprintln!("$ {cmd:?}");
    let out = cmd.output().expect("command starts");
    eprintln!(
        "exit: {:?}\n--- stdout\n{}--- stderr\n{}---",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Reads a file as text, with its path in the panic message.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Rows of a `trajectory.csv`.
pub fn read_rows(path: &Path) -> Vec<TrajectoryRow> {
    plant::log::parse_trajectory(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `|a - b| / max(1, |b|)`, the scaled difference the issue asks for.
pub fn scaled_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

/// A unique `--sim` name for one test, so that tests running at once never share a bus.
pub fn sim_name(test: &str) -> String {
    format!("t-{test}-{}", std::process::id())
}

/// An `orchestrator` started in the background, in a process group of its own. Dropping it
/// (a failing test) kills the orchestrator, whose children then die with it (they are told to on
/// the orchestrator's death), and sweeps what they left on the bus.
pub struct Background {
    /// The orchestrator process.
    pub child: std::process::Child,
    stderr_path: PathBuf,
    stdout_path: PathBuf,
    done: Option<Output>,
    /// Held while the orchestrator may run.
    turn: Option<gate::Shared>,
}

impl Background {
    /// Starts `orchestrator args`; stdout and stderr go to files in `dir`.
    pub fn start(dir: &Path, args: &[&str]) -> Self {
        Self::start_with_env(dir, args, &[])
    }

    /// [`start`](Self::start) with extra environment variables.
    pub fn start_with_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Self {
        use std::os::unix::process::CommandExt as _;
        let stdout_path = dir.join("orchestrator.stdout");
        let stderr_path = dir.join("orchestrator.stderr");
        let mut cmd = Command::new(bin("orchestrator"));
        cmd.args(args)
            .envs(env.iter().copied())
            .stdout(std::fs::File::create(&stdout_path).unwrap())
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .process_group(0);
        let turn = gate::shared();
        eprintln!("$ {cmd:?} &");
        Self {
            child: cmd.spawn().expect("orchestrator starts"),
            stderr_path,
            stdout_path,
            done: None,
            turn: Some(turn),
        }
    }

    /// Waits for the orchestrator to exit, at most `limit` (then the test fails, and dropping
    /// `self` kills it); returns its output.
    pub fn wait(&mut self, limit: std::time::Duration) -> Output {
        let what = format!("the orchestrator (pid {}) to exit", self.pid());
        let status = wait_until(&what, limit, || self.child.try_wait().unwrap());
        let out = Output {
            status,
            stdout: std::fs::read(&self.stdout_path).unwrap_or_default(),
            stderr: std::fs::read(&self.stderr_path).unwrap_or_default(),
        };
        eprintln!(
            "exit: {:?}\n--- stdout\n{}--- stderr\n{}---",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        self.done = Some(out.clone());
        self.turn = None;
        out
    }

    /// Process id of the orchestrator.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for Background {
    /// The last line of defence, for a test that failed with the run going: kills the
    /// orchestrator (its children are told to stop when it dies), then any child still there
    /// (a stopped one ignores that), sweeps the bus, and shows the orchestrator's stderr.
    fn drop(&mut self) {
        if self.done.is_some() || self.child.try_wait().ok().flatten().is_some() {
            return;
        }
        let kids = children_of(self.pid());
        let _ = self.child.kill();
        let _ = self.child.wait();
        std::thread::sleep(std::time::Duration::from_millis(300));
        let survivors: Vec<_> = kids.iter().filter(|(p, _)| process_alive(*p)).collect();
        for (pid, _) in &survivors {
            unsafe {
                libc::kill(*pid as i32, libc::SIGKILL);
            }
        }
        if !survivors.is_empty() {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        sweep_dead_nodes();
        eprintln!(
            "killed the orchestrator (pid {}) of a failed test, then {survivors:?} of its \
             children {kids:?}; swept the bus; its stderr:\n{}",
            self.child.id(),
            String::from_utf8_lossy(&std::fs::read(&self.stderr_path).unwrap_or_default())
        );
    }
}

/// Removes what dead processes left on the bus (creating a node does that).
pub fn sweep_dead_nodes() {
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    if let Ok(node) = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
    {
        let _ = node.try_cleanup_dead_nodes();
    }
}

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

/// Every iceoryx2 service and node of simulation `sim` that still exists.
pub fn bus_leftovers(sim: &str) -> Vec<String> {
    use iceoryx2::node::NodeView as _;
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    let prefix = format!("{}/{sim}/", bus_types::names::PREFIX);
    let config = Config::global_config();
    let mut left = Vec::new();
    let _ = ipc::Service::list(config, |s| {
        let name = s.static_details.name().as_str().to_string();
        if name.starts_with(&prefix) {
            left.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    });
    let _ = Node::<ipc::Service>::list(config, |n| {
        let name = match &n {
            NodeState::Alive(v) => v.details().as_ref().map(|d| d.name().as_str().to_string()),
            NodeState::Dead(v) => v.details().as_ref().map(|d| d.name().as_str().to_string()),
            _ => None,
        };
        if let Some(name) = name.filter(|n| n.starts_with(&prefix)) {
            left.push(format!("node {name}"));
        }
        CallbackProgression::Continue
    });
    left
}

/// Checks that a (possibly partial) CSV log of a run of `robots` robots holds whole ticks only:
/// it ends with a newline, and its rows are ticks `0, 1, ..., n-1` with every robot in each, in
/// id order. Returns `n`.
pub fn assert_whole_ticks(path: &Path, robots: &[u32]) -> u64 {
    let text = read(path);
    assert!(
        text.ends_with('\n'),
        "{} ends inside a line: {:?}",
        path.display(),
        &text[text.len().saturating_sub(80)..]
    );
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let ticks: Vec<(u64, u32)> = match name {
        "trajectory.csv" => plant::log::parse_trajectory(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .iter()
            .map(|r| (r.tick, r.robot))
            .collect(),
        "adaptation.csv" => plant::log::parse_adaptation(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .iter()
            .map(|r| (r.tick, r.robot))
            .collect(),
        // link.csv: tick and robot in cells 1 and 3, six cells a row.
        _ => text
            .lines()
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                assert_eq!(c.len(), 6, "{}: `{l}`", path.display());
                (c[0].parse().unwrap(), c[2].parse().unwrap())
            })
            .collect(),
    };
    assert_eq!(
        ticks.len() % robots.len(),
        0,
        "{}: {} rows are not whole ticks of {} robots",
        path.display(),
        ticks.len(),
        robots.len()
    );
    for (i, chunk) in ticks.chunks(robots.len()).enumerate() {
        let want: Vec<(u64, u32)> = robots.iter().map(|r| (i as u64, *r)).collect();
        assert_eq!(chunk, want.as_slice(), "{}: tick {i}", path.display());
    }
    (ticks.len() / robots.len()) as u64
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

/// Waits until the orchestrator has its plant and three agents running; returns them.
pub fn wait_for_children(bg: &Background) -> Vec<(u32, String)> {
    let pid = bg.pid();
    let what = format!("the plant and 3 agents of the orchestrator (pid {pid})");
    wait_until(&what, std::time::Duration::from_secs(20), || {
        let kids = children_of(pid);
        let agents = kids.iter().filter(|(_, c)| c == "agent").count();
        (agents == 3 && kids.iter().any(|(_, c)| c == "plant")).then_some(kids)
    })
}

/// Starts `orchestrator spawn --robots 3` on simulation `sim` into `dir/out`, with `extra` flags.
pub fn spawn_3(dir: &std::path::Path, sim: &str, out: &str, extra: &[&str]) -> Background {
    let out = dir.join(out);
    let mut args = vec![
        "spawn",
        "--robots",
        "3",
        "--sim",
        sim,
        "--out",
        out.to_str().expect("UTF-8 path"),
    ];
    args.extend_from_slice(extra);
    Background::start(dir, &args)
}

/// The pid of robot `robot`'s agent among `kids`: its command line names it.
pub fn agent_of(kids: &[(u32, String)], robot: u32) -> u32 {
    let flag = format!("--robot\u{0}{robot}\u{0}");
    kids.iter()
        .map(|(p, _)| *p)
        .find(|p| read(std::path::Path::new(&format!("/proc/{p}/cmdline"))).contains(&flag))
        .unwrap_or_else(|| panic!("no agent of robot {robot} among {kids:?}"))
}
