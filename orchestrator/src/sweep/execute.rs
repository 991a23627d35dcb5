//! One run of a sweep: `orchestrator simulate` (or `spawn`) as a child process on the run's
//! directory, and its record, `run.json`, written once the child has ended on its own.
//!
//! A run directory holds `scenario.toml` (written by the plan: the run alone is
//! `orchestrator simulate --scenario DIR/scenario.toml`), the runner's outputs, and `run.json`.
//! A run without `run.json`, or whose `run.json` was made from another `scenario.toml`, is not
//! finished: a sweep started again makes it anew. A child that a signal of the sweep's own
//! ends (Ctrl-C, SIGTERM, the sweep's death) leaves no record.

use std::io::Read as _;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::experiment::Runner;

/// The record of a finished run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// FNV-1a (64 bits, hex) of the `scenario.toml` it ran.
    pub scenario_hash: String,
    /// The runner's exit code; `None` when a signal killed it.
    pub exit_code: Option<i32>,
    /// Wall time of the child, in s.
    pub wall_time_s: f64,
    /// For a failed run: its error (the runner's last `error:` line, or how it ended).
    pub message: Option<String>,
}

impl RunRecord {
    /// Whether the run succeeded.
    pub fn ok(&self) -> bool {
        self.exit_code == Some(0)
    }
}

/// FNV-1a, 64 bits, of `text`, in hex: stable across builds and platforms (std's hasher is not).
pub fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// `DIR/run.json`.
pub fn record_path(dir: &Path) -> PathBuf {
    dir.join("run.json")
}

/// The record of the run in `dir` if it is finished for `scenario_toml`.
pub fn finished(dir: &Path, scenario_toml: &str) -> Option<RunRecord> {
    let text = std::fs::read_to_string(record_path(dir)).ok()?;
    let record: RunRecord = serde_json::from_str(&text).ok()?;
    let summary_there = dir.join("summary.json").is_file();
    (record.scenario_hash == fnv1a(scenario_toml) && (summary_there || !record.ok()))
        .then_some(record)
}

/// Writes `record` into `dir/run.json` (through a hidden file renamed when complete).
pub fn write_record(dir: &Path, record: &RunRecord) -> anyhow::Result<()> {
    let path = record_path(dir);
    let tmp = dir.join(".run.json.tmp");
    let text = serde_json::to_string_pretty(record)? + "\n";
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, &path)?;
    Ok(())
}

/// How one run ended.
pub enum Ended {
    /// On its own: record it.
    Recorded(RunRecord),
    /// Stopped by the sweep's interruption: no record.
    Interrupted,
}

/// Runs the scenario of `dir/scenario.toml` with `runner` (`orchestrator` is `exe`), its
/// outputs into `dir`, extra runner flags `flags`; `stop` says when the sweep is interrupted.
/// `sim` names the simulation of a `spawn` run (unique among the sweep's runs at one time).
pub fn run(
    exe: &Path,
    dir: &Path,
    runner: Runner,
    flags: &[String],
    sim: &str,
    stop: &dyn Fn() -> bool,
) -> anyhow::Result<Ended> {
    let scenario = dir.join("scenario.toml");
    let scenario_toml = std::fs::read_to_string(&scenario)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", scenario.display()))?;
    let _ = std::fs::remove_file(record_path(dir));
    let mut cmd = Command::new(exe);
    match runner {
        Runner::Spawn => cmd.args(["spawn", "--sim", sim]),
        Runner::Simulate | Runner::Auto => cmd.arg("simulate"),
    };
    cmd.arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(dir)
        .args(flags)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: only async-signal-safe calls in the forked child.
    let parent = unsafe { libc::getpid() };
    unsafe {
        cmd.pre_exec(move || crate::cosim::children::die_with_parent(parent));
    }
    let start = Instant::now();
    let mut child = cmd
        .spawn()
        .map_err(|e| anyhow::anyhow!("cannot start {}: {e}", exe.display()))?;
    let mut stderr = child.stderr.take().expect("piped");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let mut signalled = false;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if !signalled && stop() {
            // The terminal's Ctrl-C reached the child too; a SIGTERM of the sweep alone did not.
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            signalled = true;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    let stderr = reader.join().unwrap_or_default();
    let code = status.code();
    if stop() || code == Some(bus_types::codes::OrchestratorExit::Interrupted as i32) {
        return Ok(Ended::Interrupted);
    }
    let message = (code != Some(0)).then(|| failure(&stderr, status));
    Ok(Ended::Recorded(RunRecord {
        scenario_hash: super::execute::fnv1a(&scenario_toml),
        exit_code: code,
        wall_time_s,
        message,
    }))
}

/// The message of a failed run: its last `error:` line, else its last line, else how it ended.
fn failure(stderr: &str, status: std::process::ExitStatus) -> String {
    let lines: Vec<&str> = stderr
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let ended = format!("the runner {}", crate::cosim::children::describe(status));
    match lines
        .iter()
        .rev()
        .find_map(|l| l.strip_prefix("error: "))
        .or(lines.last().copied())
    {
        Some(line) => line.to_string(),
        None => ended,
    }
}

/// Keeps only `scenario.toml`, `summary.json` and `run.json` of a run directory.
pub fn keep_summary_only(dir: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        if ["scenario.toml", "summary.json", "run.json"]
            .iter()
            .any(|k| name == *k)
        {
            continue;
        }
        let path = entry.path();
        if entry.file_type()?.is_dir() {
            std::fs::remove_dir_all(&path)?;
        } else {
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_is_the_published_function() {
        // The FNV test vectors of draft-eastlake-fnv: "" and "a".
        assert_eq!(fnv1a(""), "cbf29ce484222325");
        assert_eq!(fnv1a("a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn a_failure_is_the_last_error_line() {
        use std::os::unix::process::ExitStatusExt as _;
        let st = std::process::ExitStatus::from_raw(1 << 8);
        assert_eq!(failure("x\nerror: bad gain\nmore\n", st), "bad gain");
        assert_eq!(failure("only this\n", st), "only this");
        assert_eq!(failure("", st), "the runner exited with code 1");
    }
}
