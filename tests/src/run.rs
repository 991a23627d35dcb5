//! The real `orchestrator` binary driven as a user runs it: [`Run`] builds a `spawn` or
//! `simulate` command line from typed settings, with a scratch directory and a `--sim` name of
//! its own, prints it, and returns how it ended ([`Finished`]); [`orchestrator`] runs any other
//! verb.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use crate::background::Background;
use crate::{gate, read, read_rows, TrajectoryRow};

/// Directory holding the workspace's binaries (`target/debug` or `target/release`): the test
/// executable lives in its `deps/` subfolder.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir");
    deps.parent().expect("profile dir").to_path_buf()
}

/// Runs `cargo build ARGS` into this target directory with this profile (release or debug),
/// panicking with `what` when it fails.
pub fn cargo_build(args: &[&OsStr], what: &str) {
    let profile = bin_dir();
    let target = profile.parent().expect("target dir");
    let mut cmd = Command::new(option_env!("CARGO").unwrap_or("cargo"));
    // The workspace's release profile (debug = 1), so that a crate outside the workspace reuses
    // the workspace's compiled dependencies instead of building them again with its own.
    cmd.arg("build")
        .args(args)
        .env("CARGO_TARGET_DIR", target)
        .env("CARGO_PROFILE_RELEASE_DEBUG", "1");
    if profile.file_name().is_some_and(|n| n == "release") {
        cmd.arg("--release");
    }
    eprintln!("$ {cmd:?}");
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "{what} does not build");
}

/// `orchestrator add-follower --sim SIM ARGS...`, once the simulation started in the background
/// has made its services (until then the tool finds no simulation of that name).
pub fn add_follower_to(sim: &str, args: &[&str]) -> Exit {
    crate::wait_until(
        "the simulation answers",
        std::time::Duration::from_secs(30),
        || {
            let mut all = vec!["add-follower", "--sim", sim];
            all.extend_from_slice(args);
            let add = orchestrator(&all);
            (!add.stderr.contains("is running (start one")).then_some(add)
        },
    )
}

/// The example agent `agents/examples/slot-tracker` (a crate outside the workspace, built as
/// a user builds one), built into this target directory on first use.
pub fn slot_tracker() -> PathBuf {
    static BUILT: std::sync::Once = std::sync::Once::new();
    let exe = bin_dir().join("slot-tracker");
    BUILT.call_once(|| {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../agents/examples/slot-tracker/Cargo.toml");
        cargo_build(
            &[OsStr::new("--manifest-path"), manifest.as_os_str()],
            "the example agent",
        );
    });
    assert!(exe.exists(), "{} was not built", exe.display());
    exe
}

/// Path of a workspace binary; panics with a hint when it was not built.
///
/// `cargo test` builds a package's binaries only when that package has integration tests of
/// its own; `formation-host` (package formation-hosts) has none, so a plain `cargo test
/// --workspace` does not build it, and it is built here on first use.
fn bin(name: &str) -> PathBuf {
    static FORMATION_HOST: std::sync::Once = std::sync::Once::new();
    let p = bin_dir().join(name);
    if name == "formation-host" && !p.exists() {
        FORMATION_HOST.call_once(|| {
            cargo_build(
                &[OsStr::new("-p"), OsStr::new("formation-hosts")],
                "formation-host",
            )
        });
    }
    assert!(
        p.exists(),
        "{} is missing: build the workspace first (cargo build --workspace, or run the tests with cargo test --workspace)",
        p.display()
    );
    p
}

/// Path of a workspace binary (built on first use where [`binary_command`] would be).
pub fn bin_path(name: &str) -> PathBuf {
    bin(name)
}

/// A fresh, empty scratch directory, `test-scratch/<name>` under the target directory. `name`
/// may have `/` in it: `test/run` is a run's own folder inside its test's.
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = bin_dir().join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// A unique `--sim` name for `name` (a test or a run of one), so that tests running at once
/// never share a bus: `t-<name>-<pid>`, with `/` made `-`.
pub fn sim_name(name: &str) -> String {
    let sim = format!("t-{}-{}", name.replace('/', "-"), std::process::id());
    assert!(
        sim.len() <= 64,
        "--sim name `{sim}` is longer than the 64 characters allowed: shorten `{name}`"
    );
    sim
}

/// How a finished command ended, and everything it wrote to stdout and stderr.
#[derive(Debug)]
pub struct Exit {
    /// The exit status.
    pub status: ExitStatus,
    /// All of stdout, lossily decoded.
    pub stdout: String,
    /// All of stderr, lossily decoded.
    pub stderr: String,
}

impl Exit {
    /// The exit code (`None` when a signal ended it).
    pub fn code(&self) -> Option<i32> {
        self.status.code()
    }

    /// Whether it exited 0.
    pub fn success(&self) -> bool {
        self.status.success()
    }

    /// Prints the exit and everything written: the test's output shows it when the test fails.
    pub(crate) fn show(&self) {
        eprintln!(
            "exit: {:?}\n--- stdout\n{}--- stderr\n{}---",
            self.status, self.stdout, self.stderr
        );
    }
}

/// Runs `orchestrator args` (any verb), printing the command and, afterwards, everything it
/// wrote; returns how it ended, whatever that was.
pub fn orchestrator(args: &[&str]) -> Exit {
    binary("orchestrator", args)
}

/// Runs the workspace binary `name` (`plant`, `agent`, `orchestrator`) with `args`, as a user
/// starts one by hand, printing the command and, afterwards, everything it wrote; returns how
/// it ended, whatever that was.
pub fn binary(name: &str, args: &[&str]) -> Exit {
    let mut cmd = binary_command(name);
    cmd.args(args);
    run(&mut cmd)
}

/// The command `orchestrator args`, unstarted: for a test that signals it (say, a tool waiting
/// for an answer).
pub fn orchestrator_command(args: &[&str]) -> Command {
    let mut cmd = Command::new(bin("orchestrator"));
    cmd.args(args);
    cmd
}

/// [`orchestrator`] with a deadline: a command still running after `deadline` is killed with
/// every process it started (its process group) and the test fails, naming it. For commands
/// whose hang is what the test is about.
pub fn orchestrator_within(args: &[&str], deadline: std::time::Duration) -> Exit {
    use std::io::Read as _;
    use std::os::unix::process::CommandExt as _;
    let _turn = gate::shared();
    let mut cmd = Command::new(bin("orchestrator"));
    cmd.args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .process_group(0);
    eprintln!("$ {cmd:?}  (deadline {deadline:?})");
    let mut child = cmd.spawn().expect("command starts");
    let group = KillGroup(child.id());
    // Drained beside the wait, so that a chatty command never blocks on a full pipe.
    let drain = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            String::from_utf8_lossy(&v).into_owned()
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("piped")));
    let err = drain(Box::new(child.stderr.take().expect("piped")));
    let what = format!("`orchestrator {}` to exit", args.join(" "));
    let status = crate::wait_until(&what, deadline, || child.try_wait().unwrap());
    std::mem::forget(group);
    let exit = Exit {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    };
    exit.show();
    exit
}

/// Kills a process group when dropped (by a test failing while it runs).
struct KillGroup(u32);

impl Drop for KillGroup {
    fn drop(&mut self) {
        // SAFETY: kill(2) of the group of a child this test started.
        unsafe {
            libc::kill(-(self.0 as i32), libc::SIGKILL);
        }
    }
}

/// The command of the workspace binary `name`, for a test that starts it its own way (many at
/// once, say); see [`binary`] for one run to its end.
pub fn binary_command(name: &str) -> Command {
    Command::new(bin(name))
}

/// [`orchestrator`], also returning the process id it ran as (which names its bench
/// simulations, `bench-PID`).
pub fn orchestrator_with_pid(args: &[&str]) -> (u32, Exit) {
    let _turn = gate::shared();
    let mut cmd = Command::new(bin("orchestrator"));
    cmd.args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    eprintln!("$ {cmd:?}");
    let child = cmd.spawn().expect("command starts");
    let pid = child.id();
    let out = child.wait_with_output().expect("command ends");
    let exit = Exit {
        status: out.status,
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    exit.show();
    (pid, exit)
}

/// Runs `cmd` in a shared turn ([`gate`]), printing it and, afterwards, everything it wrote.
fn run(cmd: &mut Command) -> Exit {
    let _turn = gate::shared();
    eprintln!("$ {cmd:?}");
    let out = cmd.output().expect("command starts");
    let exit = Exit {
        status: out.status,
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    exit.show();
    exit
}

/// One `orchestrator spawn` or `orchestrator simulate` run, built from typed settings. Each run
/// has a fresh scratch directory (`test-scratch/<name>`, emptied when the run is built), writes
/// into its `out/` folder, and a `spawn` gets a `--sim` name of its own ([`sim_name`]).
///
/// [`run`](Self::run) runs it to its end, [`start`](Self::start) in the background. A run is
/// expected to exit 0, and the test fails, showing its output, when it does not; say
/// [`unchecked`](Self::unchecked) for a run that is meant to fail, then check its exit.
///
/// ```no_run
/// # use formation_tests::Run;
/// let done = Run::spawn("cosim/spin")
///     .robots(3)
///     .scenario("wedge-s-curve")
///     .duration(2.0)
///     .wait("spin")
///     .tick_timeout(1.0)
///     .flag("--no-nn")
///     .run();
/// assert_eq!(done.rows().len(), 3 * 2001);
/// ```
#[must_use = "a run does nothing until `run` or `start`"]
#[derive(Debug)]
pub struct Run {
    verb: &'static str,
    name: String,
    dir: PathBuf,
    sim: Option<String>,
    args: Vec<OsString>,
    env: Vec<(String, String)>,
    robots: Option<u32>,
    /// `--robots-per-agent`: robots one agent process runs.
    per_agent: u32,
    /// The soft and hard limits of open files the orchestrator starts with (`ulimit -n`).
    open_files: Option<(u64, u64)>,
    checked: bool,
}

impl Run {
    /// An `orchestrator spawn` run (the multi-process co-simulation) named `name`.
    pub fn spawn(name: &str) -> Self {
        Self::new("spawn", name, Some(sim_name(name)))
    }

    /// An `orchestrator simulate` run (the single-process reference run) named `name`.
    pub fn simulate(name: &str) -> Self {
        Self::new("simulate", name, None)
    }

    fn new(verb: &'static str, name: &str, sim: Option<String>) -> Self {
        Self {
            verb,
            name: name.to_string(),
            dir: scratch_dir(name),
            sim,
            args: Vec::new(),
            env: Vec::new(),
            robots: None,
            per_agent: 1,
            open_files: None,
            checked: true,
        }
    }

    /// Starts the orchestrator with `soft` and `hard` limits of open files, as `ulimit -Sn
    /// SOFT; ulimit -Hn HARD` would.
    pub fn open_files(mut self, soft: u64, hard: u64) -> Self {
        self.open_files = Some((soft, hard));
        self
    }

    /// `--robots N`.
    pub fn robots(mut self, n: u32) -> Self {
        self.robots = Some(n);
        self.arg("--robots", n.to_string())
    }

    /// `--robots-per-agent K` (`spawn`): the robots run K to an agent process.
    pub fn robots_per_agent(mut self, k: u32) -> Self {
        self.per_agent = k;
        self.arg("--robots-per-agent", k.to_string())
    }

    /// `--scenario`: a built-in scenario's name or a file.
    pub fn scenario(self, scenario: impl AsRef<OsStr>) -> Self {
        self.arg("--scenario", scenario)
    }

    /// `--duration`, in s (`f64::INFINITY`: until stopped).
    pub fn duration(self, s: f64) -> Self {
        self.arg("--duration", s.to_string())
    }

    /// `--wait`: `block`, `spin` or `auto`.
    pub fn wait(self, mode: &str) -> Self {
        self.arg("--wait", mode)
    }

    /// `--tick-timeout`, in s.
    pub fn tick_timeout(self, s: f64) -> Self {
        self.arg("--tick-timeout", s.to_string())
    }

    /// `--startup-timeout`, in s.
    pub fn startup_timeout(self, s: f64) -> Self {
        self.arg("--startup-timeout", s.to_string())
    }

    /// `--realtime`: paced at `factor` times real time.
    pub fn realtime(self, factor: f64) -> Self {
        self.arg("--realtime", factor.to_string())
    }

    /// `--formation`: a generated formation's shape.
    pub fn formation(self, shape: &str) -> Self {
        self.arg("--formation", shape)
    }

    /// `--external`: robot `robot`'s agent is left to be started by hand.
    pub fn external(self, robot: u32) -> Self {
        self.arg("--external", robot.to_string())
    }

    /// `--link-delay`, in ticks.
    pub fn link_delay(self, ticks: u64) -> Self {
        self.arg("--link-delay", ticks.to_string())
    }

    /// `--link-drop`: the probability that a leader's share is lost.
    pub fn link_drop(self, probability: f64) -> Self {
        self.arg("--link-drop", probability.to_string())
    }

    /// `--seed` of the link losses.
    pub fn seed(self, seed: u64) -> Self {
        self.arg("--seed", seed.to_string())
    }

    /// A flag without a value, such as `--no-nn` or `--plot`.
    pub fn flag(mut self, flag: &str) -> Self {
        self.args.push(flag.into());
        self
    }

    /// `flag value`, as given: for values that no typed setting can say (a malformed one).
    pub fn arg(mut self, flag: &str, value: impl AsRef<OsStr>) -> Self {
        self.args.push(flag.into());
        self.args.push(value.as_ref().to_owned());
        self
    }

    /// An environment variable of the orchestrator (and so of its children).
    pub fn env(mut self, key: &str, value: &str) -> Self {
        self.env.push((key.to_string(), value.to_string()));
        self
    }

    /// Runs on the bus named `sim` (another run's, say) instead of a name of its own.
    pub fn sim(mut self, sim: &str) -> Self {
        assert!(self.sim.is_some(), "`simulate` has no --sim name");
        self.sim = Some(sim.to_string());
        self
    }

    /// The run may end as it will: the test checks its exit.
    pub fn unchecked(mut self) -> Self {
        self.checked = false;
        self
    }

    /// The run's scratch directory, for its input files.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The `--sim` name of a `spawn` run.
    pub fn sim_name(&self) -> &str {
        self.sim.as_deref().expect("`simulate` has no --sim name")
    }

    fn out(&self) -> PathBuf {
        self.dir.join("out")
    }

    fn command(&self) -> Command {
        let mut cmd = Command::new(bin("orchestrator"));
        cmd.arg(self.verb);
        if let Some(sim) = &self.sim {
            cmd.args(["--sim", sim]);
        }
        cmd.arg("--out")
            .arg(self.out())
            .args(&self.args)
            .envs(self.env.iter().map(|(k, v)| (k, v)));
        if let Some((soft, hard)) = self.open_files {
            use std::os::unix::process::CommandExt as _;
            let l = libc::rlimit {
                rlim_cur: soft,
                rlim_max: hard,
            };
            // SAFETY: setrlimit is async-signal-safe and touches only the forked child.
            unsafe {
                cmd.pre_exec(move || match libc::setrlimit(libc::RLIMIT_NOFILE, &l) {
                    0 => Ok(()),
                    _ => Err(std::io::Error::last_os_error()),
                });
            }
        }
        cmd
    }

    /// Runs to its end; returns how it ended. Fails the test, showing the run's output, when it
    /// did not exit 0 (unless [`unchecked`](Self::unchecked)).
    pub fn run(self) -> Finished {
        let exit = run(&mut self.command());
        Finished::check(exit, self.describe(), self.out(), self.sim, self.checked)
    }

    /// Starts the run in the background, in a process group of its own; stdout and stderr go to
    /// files in its scratch directory. See [`Background`].
    pub fn start(self) -> Background {
        let cmd = self.command();
        Background::start(
            cmd,
            &self.dir,
            self.describe(),
            self.out(),
            self.sim,
            // The agent processes: the robots, `per_agent` to a process.
            self.robots.unwrap_or(3).div_ceil(self.per_agent.max(1)),
            self.checked,
        )
    }

    fn describe(&self) -> String {
        format!("{} run `{}`", self.verb, self.name)
    }
}

/// A `spawn` or `simulate` run that has ended: its exit, what it printed, and where it wrote.
#[derive(Debug)]
pub struct Finished {
    /// The exit status.
    pub status: ExitStatus,
    /// All of stdout, lossily decoded.
    pub stdout: String,
    /// All of stderr, lossily decoded.
    pub stderr: String,
    /// The run's `--out` directory.
    pub out: PathBuf,
    sim: Option<String>,
}

impl Finished {
    pub(crate) fn check(
        exit: Exit,
        what: String,
        out: PathBuf,
        sim: Option<String>,
        checked: bool,
    ) -> Self {
        assert!(
            !checked || exit.success(),
            "{what} ended with {} (expected exit 0); stderr:\n{}",
            exit.status,
            exit.stderr
        );
        Self {
            status: exit.status,
            stdout: exit.stdout,
            stderr: exit.stderr,
            out,
            sim,
        }
    }

    /// The exit code (`None` when a signal ended it).
    pub fn code(&self) -> Option<i32> {
        self.status.code()
    }

    /// Whether it exited 0.
    pub fn success(&self) -> bool {
        self.status.success()
    }

    /// The `--sim` name of a `spawn` run.
    pub fn sim(&self) -> &str {
        self.sim.as_deref().expect("`simulate` has no --sim name")
    }

    /// The path of `file` in the output directory.
    pub fn path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }

    /// The text of `file` in the output directory.
    pub fn file(&self, file: &str) -> String {
        read(&self.path(file))
    }

    /// The rows of its `trajectory.csv`.
    pub fn rows(&self) -> Vec<TrajectoryRow> {
        read_rows(&self.path("trajectory.csv"))
    }
}
