//! The agents a daemon runs for one simulation: each in a process group of its own, told to die
//! with the daemon's thread that started it (so a daemon killed with SIGKILL leaves none behind),
//! stopped by signal with a grace period, and always reaped.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use bus_types::orchestrator_to_host::Join;
use bus_types::{AgentArgs, WaitMode};

use crate::programs::Program;

/// How long agents get to exit by themselves once told to (the orchestrator's grace).
pub const GRACE: Duration = Duration::from_secs(3);

/// The command line of robot `id`'s agent on this host: the declared `program` (or the built-in
/// agent), with the arguments the orchestrator gives a local agent (`--sim`, `--scenario`,
/// `--robot`, `--wait block`, and a joiner's slot).
pub fn agent_command(
    program: &Program,
    sim: &str,
    scenario_file: &Path,
    id: u32,
    join: Option<&Join>,
) -> Command {
    let mut c = Command::new(&program.command[0]);
    let args = AgentArgs {
        sim: sim.to_string(),
        scenario: scenario_file.to_string_lossy().into_owned(),
        robots: vec![id],
        wait: WaitMode::Block,
        join: join.map(Join::slot),
    };
    c.args(&program.command[1..])
        .args(args.command_line())
        .envs(&program.env);
    c
}

/// One running agent.
pub struct AgentProcess {
    /// Its robot.
    pub robot: u32,
    child: Child,
    status: Option<ExitStatus>,
    /// When it was told to stop, if it was.
    pub told: Option<Instant>,
}

impl AgentProcess {
    /// Starts `cmd` for `robot` in a process group of its own, with SIGTERM sent to it should the
    /// calling thread die.
    pub fn spawn(robot: u32, mut cmd: Command) -> anyhow::Result<Self> {
        use std::os::unix::process::CommandExt as _;
        cmd.stdin(Stdio::null()).process_group(0);
        // SAFETY: getpid has no preconditions.
        let parent = unsafe { libc::getpid() };
        // SAFETY: prctl, getppid, _exit and close_range are async-signal-safe and touch only the
        // forked child.
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The daemon died between the fork and the prctl: do not run on alone.
                if libc::getppid() != parent {
                    libc::_exit(1);
                }
                // The daemon's bus files stay with it.
                bus_types::close_inherited_files_on_exec()
            });
        }
        let child = cmd.spawn().with_context(|| {
            format!(
                "cannot start robot {robot}'s agent ({:?})",
                cmd.get_program()
            )
        })?;
        Ok(Self {
            robot,
            child,
            status: None,
            told: None,
        })
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status, if it has exited (reaps it).
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
            }
        }
        self.status
    }

    /// Sends `signal` to its process group, unless it has exited.
    pub fn signal(&mut self, signal: libc::c_int) {
        if self.poll().is_none() {
            // SAFETY: kill(2) on our own child's process group.
            unsafe {
                libc::kill(-(self.child.id() as libc::pid_t), signal);
            }
        }
    }

    /// SIGTERM (and SIGCONT), noting when.
    pub fn terminate(&mut self) {
        if self.told.is_none() {
            self.signal(libc::SIGTERM);
            self.signal(libc::SIGCONT);
            self.told = Some(Instant::now());
        }
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) -> ExitStatus {
        if let Some(s) = self.poll() {
            return s;
        }
        self.signal(libc::SIGKILL);
        let s = self.child.wait().expect("waiting for a killed child");
        self.status = Some(s);
        s
    }
}

impl Drop for AgentProcess {
    fn drop(&mut self) {
        if self.poll().is_none() {
            eprintln!(
                "formation-host: killing robot {}'s agent (pid {}) on the way out",
                self.robot,
                self.pid()
            );
            self.kill();
        }
    }
}

/// A scratch directory of this daemon for one simulation (its scenario file), removed on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A fresh directory for simulation `local_sim`.
    pub fn create(local_sim: &str) -> anyhow::Result<Self> {
        let d =
            std::env::temp_dir().join(format!("formation-host-{}-{local_sim}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        Ok(Self(d))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
