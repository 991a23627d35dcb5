//! Child processes the orchestrator owns: each in its own process group, told to die with the
//! orchestrator, stopped by signal with a grace period, and always reaped. An agent on another
//! host is one too: the same handle around a [`RemoteProcess`], whose signals and exit go
//! through that host's bridge (`crate::cosim::remote` implements it).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `spawn --verbose`: the last-resort cleanup of a child says what it kills.
static VERBOSE: AtomicBool = AtomicBool::new(false);

/// Makes the cleanup of children say what it does (`spawn --verbose`) or keep quiet.
pub fn set_verbose(on: bool) {
    VERBOSE.store(on, Ordering::Relaxed);
}

/// Whether `spawn --verbose` is on.
pub fn verbose() -> bool {
    VERBOSE.load(Ordering::Relaxed)
}

/// What a child process is, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The plant process.
    Plant,
    /// The agent of robot `id`.
    Robot(u32),
    /// An agent process that runs a group of robots (`spawn --robots-per-agent`), the first of
    /// them `id`; [`ChildProcess::robots`] has them all.
    Group(u32),
    /// The live view's server (`spawn --view`): no part of the lockstep.
    View,
    /// The bridge to another host (`formation-host bridge`).
    Bridge,
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Role::Plant => f.write_str("the plant"),
            Role::Robot(id) => write!(f, "robot {id}"),
            Role::Group(id) => write!(f, "the group of robot {id}"),
            Role::View => f.write_str("the view"),
            Role::Bridge => f.write_str("the bridge"),
        }
    }
}

impl Role {
    /// The process, for messages: "robot 2's agent", "the plant".
    pub fn process(&self) -> String {
        match self {
            Role::Robot(id) => format!("robot {id}'s agent"),
            Role::Group(id) => format!("the agent of robot {id}'s group"),
            other => other.to_string(),
        }
    }
}

/// Where `cmd`'s program is, as `Command::spawn` will look for it (a program without a `/` in
/// the `PATH` the child gets, else relative to its working folder), or why it cannot start:
/// ``program `pyhton3` not found in PATH (/usr/local/bin:/usr/bin)``.
pub fn find_program(cmd: &Command) -> Result<PathBuf, String> {
    use std::os::unix::fs::PermissionsExt as _;
    let program = Path::new(cmd.get_program());
    let shown = program.display();
    let executable = |p: &Path| {
        std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    };
    if cmd.get_program().as_encoded_bytes().contains(&b'/') {
        let full = match cmd.get_current_dir() {
            Some(dir) => dir.join(program),
            None => program.to_path_buf(),
        };
        return match std::fs::metadata(&full) {
            Err(_) => Err(format!("program `{shown}` not found")),
            Ok(m) if !m.is_file() => Err(format!("program `{shown}` is not a file")),
            Ok(_) if !executable(&full) => Err(format!(
                "program `{shown}` is not executable (chmod +x it, or name its interpreter first)"
            )),
            Ok(_) => Ok(full),
        };
    }
    let path = cmd
        .get_envs()
        .find(|(k, _)| *k == "PATH")
        .map(|(_, v)| v.map(|v| v.to_os_string()).unwrap_or_default())
        .or_else(|| std::env::var_os("PATH"))
        .unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join(program))
        .find(|p| executable(p))
        .ok_or_else(|| {
            format!(
                "program `{shown}` not found in PATH ({})",
                path.to_string_lossy()
            )
        })
}

/// A running child, reaped exactly once.
pub struct ChildProcess {
    /// What it is.
    pub role: Role,
    /// The robots it runs: one for [`Role::Robot`], the group for [`Role::Group`], none for the
    /// others.
    robots: Vec<u32>,
    child: Proc,
    status: Option<ExitStatus>,
}

/// Where a child runs.
enum Proc {
    /// A process of this host.
    Local(Child),
    /// An agent on another host, started, signalled and reaped by its daemon.
    Remote(Box<dyn RemoteProcess>),
}

/// A process on another host, as a [`ChildProcess`] handles it: started, signalled and reaped
/// there by someone this host talks to.
pub trait RemoteProcess: Send {
    /// Its pid on its host.
    fn pid(&self) -> u32;
    /// Its host.
    fn host(&self) -> &str;
    /// Its exit status, once known (or once it can no longer be learnt).
    fn exit_status(&self) -> Option<ExitStatus>;
    /// Has `signal` sent to it.
    fn signal(&self, signal: libc::c_int);
    /// Waits (a few seconds at most) for its exit after SIGKILL.
    fn wait_killed(&self) -> ExitStatus;
}

impl ChildProcess {
    /// Starts `cmd` in a process group of its own (so a terminal's Ctrl-C reaches only the
    /// orchestrator, which stops the children in order), with SIGTERM sent to it should the
    /// orchestrator die, and, with `cpu`, bound to that one CPU.
    pub fn spawn(role: Role, mut cmd: Command, cpu: Option<usize>) -> anyhow::Result<Self> {
        cmd.stdin(Stdio::null());
        Self::start(role, cmd, cpu)
    }

    /// [`spawn`](Self::spawn), with its stdin and stdout piped to the orchestrator.
    pub fn spawn_piped(
        role: Role,
        mut cmd: Command,
    ) -> anyhow::Result<(Self, std::process::ChildStdin, std::process::ChildStdout)> {
        cmd.stdin(Stdio::piped()).stdout(Stdio::piped());
        let mut me = Self::start(role, cmd, None)?;
        let Proc::Local(c) = &mut me.child else {
            unreachable!("a started process is local")
        };
        let (stdin, stdout) = (c.stdin.take(), c.stdout.take());
        Ok((me, stdin.expect("piped"), stdout.expect("piped")))
    }

    fn start(role: Role, mut cmd: Command, cpu: Option<usize>) -> anyhow::Result<Self> {
        use std::os::unix::process::CommandExt as _;
        cmd.process_group(0);
        // Recorded before the fork: the child compares its parent with it once the death
        // signal is armed.
        // SAFETY: getpid has no preconditions.
        let parent = unsafe { libc::getpid() };
        // SAFETY: prctl, getppid, _exit, close_range and sched_setaffinity are async-signal-safe
        // and touch only this (forked) process; the CPU set lives on its stack; nothing allocates.
        unsafe {
            cmd.pre_exec(move || {
                die_with_parent(parent)?;
                bus_types::close_inherited_files_on_exec()?;
                if let Some(cpu) = cpu {
                    let mut set: libc::cpu_set_t = std::mem::zeroed();
                    libc::CPU_SET(cpu, &mut set);
                    if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0
                    {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        let child = cmd.spawn().map_err(|e| match find_program(&cmd) {
            Err(why) => anyhow::anyhow!("{}: {why}", role.process()),
            Ok(_) => anyhow::anyhow!(
                "cannot start {} ({}): {e}",
                role.process(),
                Path::new(cmd.get_program()).display()
            ),
        })?;
        Ok(Self {
            role,
            robots: match role {
                Role::Robot(id) => vec![id],
                _ => Vec::new(),
            },
            child: Proc::Local(child),
            status: None,
        })
    }

    /// Starts the agent process of the group `robots` (at least one) with `cmd`.
    pub fn spawn_group(robots: &[u32], cmd: Command, cpu: Option<usize>) -> anyhow::Result<Self> {
        let role = match robots {
            [one] => Role::Robot(*one),
            many => Role::Group(many[0]),
        };
        let mut me = Self::spawn(role, cmd, cpu)?;
        me.robots = robots.to_vec();
        Ok(me)
    }

    /// The robots it runs.
    pub fn robots(&self) -> &[u32] {
        &self.robots
    }

    /// Whether it runs robot `id`.
    pub fn runs(&self, id: u32) -> bool {
        self.robots.contains(&id)
    }

    /// Whether it is the process of a group (several robots), on this host.
    pub fn is_local_group(&self) -> bool {
        matches!(self.role, Role::Group(_)) && self.host().is_none()
    }

    /// It runs robot `id` too, a joiner handed to its group (`add-follower --into-group`).
    pub fn host_robot(&mut self, id: u32) {
        if !self.runs(id) {
            self.robots.push(id);
        }
    }

    /// The handle of robot `id`'s agent that runs on another host.
    pub fn remote(id: u32, agent: impl RemoteProcess + 'static) -> Self {
        Self {
            role: Role::Robot(id),
            robots: vec![id],
            child: Proc::Remote(Box::new(agent)),
            status: None,
        }
    }

    /// Process id (on its host).
    pub fn pid(&self) -> u32 {
        match &self.child {
            Proc::Local(c) => c.id(),
            Proc::Remote(r) => r.pid(),
        }
    }

    /// The other host it runs on, if it does not run on this one.
    pub fn host(&self) -> Option<&str> {
        match &self.child {
            Proc::Local(_) => None,
            Proc::Remote(r) => Some(r.host()),
        }
    }

    /// "robot 2 (pid 4121)", or "robot 2 (pid 4121 on host B)": what messages call it.
    pub fn whom(&self) -> String {
        let what = match self.role {
            Role::Group(_) => format!("the agent of robots {}", bus_types::text::ids(&self.robots)),
            role => role.to_string(),
        };
        match self.host() {
            None => format!("{what} (pid {})", self.pid()),
            Some(h) => format!("{what} (pid {} on host {h})", self.pid()),
        }
    }

    /// The exit status, if it has exited (reaps it).
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = match &mut self.child {
                Proc::Local(c) => c.try_wait().ok().flatten(),
                Proc::Remote(r) => r.exit_status(),
            };
        }
        self.status
    }

    /// Sends `signal` to the child's process group.
    pub fn signal(&self, signal: libc::c_int) {
        if self.status.is_none() {
            match &self.child {
                // SAFETY: kill(2) on our own child's process group.
                Proc::Local(c) => unsafe {
                    libc::kill(-(c.id() as libc::pid_t), signal);
                },
                Proc::Remote(r) => r.signal(signal),
            }
        }
    }

    /// Waits up to `grace` for the child to exit by itself.
    pub fn wait_for(&mut self, grace: Duration) -> Option<ExitStatus> {
        self.wait_for_unless(grace, || false)
    }

    /// Waits up to `grace` for the child to exit by itself, giving up as soon as `give_up()`
    /// holds (a second Ctrl-C, say).
    pub fn wait_for_unless(
        &mut self,
        grace: Duration,
        mut give_up: impl FnMut() -> bool,
    ) -> Option<ExitStatus> {
        let start = Instant::now();
        loop {
            if let Some(s) = self.poll() {
                return Some(s);
            }
            if start.elapsed() >= grace || give_up() {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Stops the child: SIGTERM (and SIGCONT), up to `grace` to exit, then SIGKILL. Idempotent.
    pub fn shutdown(&mut self, grace: Duration) -> ExitStatus {
        self.shutdown_unless(grace, || false)
    }

    /// [`shutdown`](Self::shutdown), cutting the grace short (straight to SIGKILL) once
    /// `give_up()` holds.
    pub fn shutdown_unless(
        &mut self,
        grace: Duration,
        give_up: impl FnMut() -> bool,
    ) -> ExitStatus {
        if let Some(s) = self.poll() {
            return s;
        }
        self.signal(libc::SIGTERM);
        // A stopped (SIGSTOP) process acts on SIGTERM only once continued.
        self.signal(libc::SIGCONT);
        if let Some(s) = self.wait_for_unless(grace, give_up) {
            return s;
        }
        self.kill()
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) -> ExitStatus {
        if let Some(s) = self.poll() {
            return s;
        }
        self.signal(libc::SIGKILL);
        let s = match &mut self.child {
            Proc::Local(c) => c.wait().expect("waiting for a killed child"),
            Proc::Remote(r) => r.wait_killed(),
        };
        self.status = Some(s);
        s
    }
}

impl Drop for ChildProcess {
    /// The last line of defence: a child still running here is killed and reaped (and, with
    /// `spawn --verbose`, named: the error that got here is the message that matters).
    fn drop(&mut self) {
        if self.poll().is_none() {
            if verbose() {
                eprintln!("orchestrator: killing {} on the way out", self.whom());
            }
            self.kill();
        }
    }
}

/// "exited with code 1", "was killed by signal 9 (SIGKILL)".
pub fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt as _;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with code {c}"),
        (None, Some(sig)) => {
            let name = match sig {
                libc::SIGKILL => " (SIGKILL)",
                libc::SIGTERM => " (SIGTERM)",
                libc::SIGSEGV => " (SIGSEGV)",
                libc::SIGABRT => " (SIGABRT)",
                libc::SIGINT => " (SIGINT)",
                _ => "",
            };
            format!("was killed by signal {sig}{name}")
        }
        _ => format!("ended ({status})"),
    }
}

/// The CPU the calling thread runs on now.
pub fn current_cpu() -> usize {
    // SAFETY: sched_getcpu has no preconditions.
    let c = unsafe { libc::sched_getcpu() };
    c.max(0) as usize
}

/// In a forked child, before exec: asks for SIGTERM when the parent dies, then exits at once
/// (code 1) if `parent` is no longer its parent. An orchestrator that died between the fork and
/// the prctl sent no signal: the child has been re-parented by then and must not run on alone.
///
/// # Safety
/// Only async-signal-safe calls (prctl, getppid, _exit): fit for `pre_exec`.
pub(crate) unsafe fn die_with_parent(parent: libc::pid_t) -> std::io::Result<()> {
    if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
        return Err(std::io::Error::last_os_error());
    }
    if libc::getppid() != parent {
        libc::_exit(1);
    }
    Ok(())
}

#[cfg(test)]
mod parent_death {
    use std::os::unix::process::CommandExt as _;
    use std::process::Command;

    fn exit_code(parent: libc::pid_t) -> Option<i32> {
        let mut cmd = Command::new("true");
        // SAFETY: `die_with_parent` is fit for pre_exec.
        unsafe {
            cmd.pre_exec(move || super::die_with_parent(parent));
        }
        cmd.status().expect("`true` starts").code()
    }

    /// The race of an orchestrator dying between the fork and the prctl, played by naming a
    /// parent the child does not have: the child exits instead of running on alone.
    #[test]
    fn a_child_whose_parent_is_not_the_one_it_was_started_by_exits_at_once() {
        // SAFETY: getpid has no preconditions.
        let me = unsafe { libc::getpid() };
        assert_eq!(exit_code(me), Some(0), "its own parent: it runs");
        assert_eq!(exit_code(me + 1), Some(1), "another parent: it exits 1");
    }
}
