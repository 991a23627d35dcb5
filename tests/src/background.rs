//! A run in the background ([`Run::start`](crate::Run::start)): its handle owns the
//! orchestrator, waits for it with a deadline, and, dropped by a failing test, ends it, its
//! children and what they left on the bus.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

use crate::wait::poll_until;
use crate::{
    children_of, deadline_after, gate, process_alive, sweep_dead_nodes, wait_until, Exit, Finished,
    LOAD_MARGIN, STOP_GRACE,
};

/// An `orchestrator` started in the background, in a process group of its own. Dropping it
/// before [`wait`](Self::wait) returned (a failing test) kills the orchestrator, whose children
/// are told to stop when it dies, then any child left, and sweeps what they left on the bus.
pub struct Background {
    child: Child,
    what: String,
    out: PathBuf,
    sim: Option<String>,
    agents: u32,
    checked: bool,
    stdout_path: PathBuf,
    stderr_path: PathBuf,
    done: bool,
    /// Held while the orchestrator may run.
    turn: Option<gate::Shared>,
}

impl Background {
    /// Starts `cmd` with stdout and stderr going to files in `dir`.
    pub(crate) fn start(
        mut cmd: Command,
        dir: &Path,
        what: String,
        out: PathBuf,
        sim: Option<String>,
        agents: u32,
        checked: bool,
    ) -> Self {
        use std::os::unix::process::CommandExt as _;
        let stdout_path = dir.join("orchestrator.stdout");
        let stderr_path = dir.join("orchestrator.stderr");
        cmd.stdout(std::fs::File::create(&stdout_path).unwrap())
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .process_group(0);
        let turn = gate::shared();
        eprintln!("$ {cmd:?} &");
        Self {
            child: cmd.spawn().expect("orchestrator starts"),
            what,
            out,
            sim,
            agents,
            checked,
            stdout_path,
            stderr_path,
            done: false,
            turn: Some(turn),
        }
    }

    /// Process id of the orchestrator.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The `--sim` name of the run.
    pub fn sim(&self) -> &str {
        self.sim.as_deref().expect("`simulate` has no --sim name")
    }

    /// The run's `--out` directory.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// What the orchestrator has written to stdout so far.
    pub fn stdout_so_far(&self) -> String {
        String::from_utf8_lossy(&std::fs::read(&self.stdout_path).unwrap_or_default()).into_owned()
    }

    /// Sends `signal` (`libc::SIGINT`, say) to the orchestrator.
    pub fn signal(&self, signal: libc::c_int) {
        unsafe {
            libc::kill(self.pid() as i32, signal);
        }
    }

    /// Waits until the orchestrator has its plant and its agent processes running (as many as
    /// the run's `--robots`, else the built-in wedge's 3, `--robots-per-agent` to a process), at
    /// most 20 s; returns `(pid, command name)` of
    /// each.
    pub fn wait_for_children(&self) -> Vec<(u32, String)> {
        let (pid, agents) = (self.pid(), self.agents as usize);
        let what = format!("the plant and {agents} agents of the orchestrator (pid {pid})");
        wait_until(&what, Duration::from_secs(20), || {
            let kids = children_of(pid);
            let running = kids.iter().filter(|(_, c)| c == "agent").count();
            (running == agents && kids.iter().any(|(_, c)| c == "plant")).then_some(kids)
        })
    }

    /// Kills the agent process `group` (a group of robots) with SIGKILL and waits for the run to
    /// end: it must exit 1 naming the process and every robot it hosted (`robots`: "0-3, 7", as `bus_types::text::ids` writes them).
    pub fn kill_group_expecting(&mut self, group: u32, robots: &str) -> Finished {
        // SAFETY: a signal to a child of this test's run.
        unsafe {
            libc::kill(group as i32, libc::SIGKILL);
        }
        let out = self.wait(Duration::from_secs(60));
        assert_eq!(out.code(), Some(1), "{}", out.stderr);
        let named =
            format!("the agent of robots {robots} (pid {group}) was killed by signal 9 (SIGKILL)");
        assert!(out.stderr.contains(&named), "{}", out.stderr);
        out
    }

    /// Waits for the orchestrator to exit, at most `limit` (then the test fails, and dropping
    /// `self` kills it); returns how the run ended. Fails the test when it did not exit 0,
    /// unless the run was [`unchecked`](crate::Run::unchecked).
    pub fn wait(&mut self, limit: Duration) -> Finished {
        let what = self.exit_awaited();
        let status = wait_until(&what, limit, || self.child.try_wait().unwrap());
        self.finish(status)
    }

    /// [`wait`](Self::wait) for a long run whose wall time depends on the machine's load (a
    /// paced run with many hops per tick, say): fails the test only when the run's
    /// `trajectory.csv` has not moved on by a tick for `stall` (the run is stuck), or after
    /// [`LONGEST_RUN`]. A correct run on a loaded machine is slow, not failed.
    pub fn wait_while_progressing(&mut self, stall: Duration) -> Finished {
        let what = self.exit_awaited();
        let mut progress = Progress::new(&self.out, stall);
        let status = wait_until(&what, LONGEST_RUN, || {
            let status = self.child.try_wait().unwrap();
            if status.is_none() {
                progress.check(&self.what);
            }
            status
        });
        self.finish(status)
    }

    /// Waits until the run's `trajectory.csv` holds tick `tick`, so that a test acts at a
    /// simulated time, not after a wall-clock sleep that a loaded machine stretches; fails when
    /// the log did not grow for `stall`, or when the run ended first.
    pub fn wait_for_tick(&mut self, tick: u64, stall: Duration) {
        let mut progress = Progress::new(&self.out, stall);
        let what = format!("tick {tick} in {}", progress.log.display());
        wait_until(&what, LONGEST_RUN, || {
            if progress.check(&self.what) >= Some(tick) {
                return Some(());
            }
            assert!(
                self.child.try_wait().unwrap().is_none(),
                "{} ended before {what} (last logged: {:?})",
                self.what,
                progress.last
            );
            None
        });
    }

    fn exit_awaited(&self) -> String {
        format!(
            "the orchestrator (pid {}) of {} to exit",
            self.pid(),
            self.what
        )
    }

    /// Reads the ended orchestrator's output and checks how it ended.
    fn finish(&mut self, status: ExitStatus) -> Finished {
        let exit = Exit {
            status,
            stdout: String::from_utf8_lossy(&std::fs::read(&self.stdout_path).unwrap_or_default())
                .into_owned(),
            stderr: String::from_utf8_lossy(&std::fs::read(&self.stderr_path).unwrap_or_default())
                .into_owned(),
        };
        exit.show();
        self.done = true;
        self.turn = None;
        let what = std::mem::take(&mut self.what);
        Finished::check(exit, what, self.out.clone(), self.sim.clone(), self.checked)
    }
}

/// Whether a run's `trajectory.csv` still moves: [`check`](Self::check) fails the test when its
/// last logged tick has not changed for `stall`.
struct Progress {
    log: PathBuf,
    stall: Duration,
    last: Option<u64>,
    since: Instant,
}

impl Progress {
    fn new(out: &Path, stall: Duration) -> Self {
        let log = out.join("trajectory.csv");
        let last = last_logged_tick(&log);
        Self {
            log,
            stall,
            last,
            since: Instant::now(),
        }
    }

    /// The last logged tick now; panics, naming `run`, when it has been the same for `stall`.
    fn check(&mut self, run: &str) -> Option<u64> {
        let now = last_logged_tick(&self.log);
        if now != self.last {
            (self.last, self.since) = (now, Instant::now());
        }
        assert!(
            self.since.elapsed() < self.stall,
            "{run} stalled: {} stayed at tick {:?} for {:?}",
            self.log.display(),
            self.last,
            self.stall
        );
        now
    }
}

/// The tick of the last whole line of a growing `trajectory.csv` (`None` before the first): its
/// last few kilobytes are read, not the whole file.
fn last_logged_tick(log: &Path) -> Option<u64> {
    use std::io::{Read as _, Seek as _, SeekFrom};
    let mut f = std::fs::File::open(log).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(8192))).ok()?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail).ok()?;
    let tail = String::from_utf8_lossy(&tail);
    // Only lines ended by a newline are whole; the first may be cut by the seek.
    let whole = &tail[..tail.rfind('\n')?];
    whole
        .lines()
        .rev()
        .find_map(|l| l.split(',').next()?.parse().ok())
}

/// The longest any run waited on with [`Background::wait_while_progressing`] or
/// [`Background::wait_for_tick`] may take.
const LONGEST_RUN: Duration = Duration::from_secs(15 * 60);

impl Drop for Background {
    /// The last line of defence, for a test that failed with the run going: kills the
    /// orchestrator (its children are told to stop when it dies), then any child still there
    /// (a stopped one ignores that), sweeps the bus, and shows the orchestrator's stderr.
    fn drop(&mut self) {
        if self.done || self.child.try_wait().ok().flatten().is_some() {
            return;
        }
        let kids = children_of(self.pid());
        let _ = self.child.kill();
        let _ = self.child.wait();
        // Its children stop when they see it gone, within their grace; the others are killed.
        let gone = || kids.iter().all(|(p, _)| !process_alive(*p)).then_some(());
        let _ = poll_until(deadline_after(STOP_GRACE), gone);
        let survivors: Vec<_> = kids.iter().filter(|(p, _)| process_alive(*p)).collect();
        for (pid, _) in &survivors {
            unsafe {
                libc::kill(*pid as i32, libc::SIGKILL);
            }
        }
        let _ = poll_until(LOAD_MARGIN, gone);
        sweep_dead_nodes();
        eprintln!(
            "killed the orchestrator (pid {}) of {} left running by a failed test, then \
             {survivors:?} of its children {kids:?}; swept the bus; its stderr:\n{}",
            self.child.id(),
            self.what,
            String::from_utf8_lossy(&std::fs::read(&self.stderr_path).unwrap_or_default())
        );
    }
}
