//! The one check that two runners agree: "`spawn` writes the bytes `simulate` writes". A run's
//! output directory has the same files whichever command wrote it (`OutDir::run_log` in the
//! orchestrator), so [`assert_same_output`] compares every one of them but the runner's own
//! configuration ([`RUNNER_OWN`]), naming the first file and line that differ;
//! [`Conformance`] runs the reference (`simulate`) and `spawn` in each wait mode asked for, and
//! checks each against the reference.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::{bus_leftovers, Finished, Run};

/// Every wait mode of `spawn` (`--wait`): how its processes wait for samples. `auto` is the
/// default.
pub const WAIT_MODES: &[&str] = &["block", "spin", "auto"];

/// Files of an output directory that say how one runner ran rather than what the run was, and
/// are not compared: `plant.toml`, the plant process's configuration, which only `spawn`
/// writes (it names the run's bus).
pub const RUNNER_OWN: &[&str] = &["plant.toml"];

/// The files under `dir`, as paths relative to it, but [`RUNNER_OWN`].
fn output_files(dir: &Path) -> BTreeSet<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<PathBuf>) {
        let entries =
            std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
        for e in entries {
            let path = e.expect("a directory entry").path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                out.insert(path.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out.retain(|p| !RUNNER_OWN.iter().any(|own| p == Path::new(own)));
    out
}

/// Where `a` and `b` (the bytes of `file`) first differ: the line (1-based) and both versions
/// of it, or the byte offset of a file that is not text.
fn first_difference(file: &Path, a: &[u8], b: &[u8]) -> String {
    let (Ok(x), Ok(y)) = (std::str::from_utf8(a), std::str::from_utf8(b)) else {
        let at = a.iter().zip(b).position(|(p, q)| p != q);
        let at = at.unwrap_or(a.len().min(b.len()));
        return format!(
            "{}: first at byte {at} ({} and {} bytes)",
            file.display(),
            a.len(),
            b.len()
        );
    };
    let cut = |l: Option<&str>| match l {
        None => "(no such line: the file ends before it)".to_string(),
        Some(l) if l.chars().count() > 300 => {
            format!("{:?}...", l.chars().take(300).collect::<String>())
        }
        Some(l) => format!("{l:?}"),
    };
    let (mut xs, mut ys) = (x.split_inclusive('\n'), y.split_inclusive('\n'));
    let mut line = 1;
    loop {
        match (xs.next(), ys.next()) {
            (p, q) if p != q => {
                return format!(
                    "{}: first at line {line}\n  reference: {}\n  other:     {}",
                    file.display(),
                    cut(p),
                    cut(q)
                )
            }
            (None, None) => {
                unreachable!("{} differs, yet line by line it does not", file.display())
            }
            _ => line += 1,
        }
    }
}

/// `other` wrote what `reference` wrote, byte for byte: the same files in their output
/// directories (but [`RUNNER_OWN`]), each with the same bytes. Panics naming the runs, the
/// first file that differs and its first differing line (or the files one of them lacks).
pub fn assert_same_output(reference: &Finished, other: &Finished) {
    let (a, b) = (&reference.out, &other.out);
    let (files, theirs) = (output_files(a), output_files(b));
    assert!(
        files == theirs,
        "{} and {} hold other files: only in the reference {:?}, only in the other {:?}",
        a.display(),
        b.display(),
        files.difference(&theirs).collect::<Vec<_>>(),
        theirs.difference(&files).collect::<Vec<_>>()
    );
    assert!(
        files.contains(Path::new("trajectory.csv"))
            || files.iter().any(|p| p.starts_with("trajectory.parquet")),
        "{} has no trajectory log (neither trajectory.csv nor trajectory.parquet/): {files:?}",
        a.display()
    );
    for file in &files {
        let read = |dir: &Path| {
            std::fs::read(dir.join(file))
                .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.join(file).display()))
        };
        let (x, y) = (read(a), read(b));
        if x != y {
            panic!(
                "{} and {} differ; {}",
                a.display(),
                b.display(),
                first_difference(file, &x, &y)
            );
        }
    }
    eprintln!(
        "{} and {}: {} files alike, byte for byte: {files:?}",
        a.display(),
        b.display(),
        files.len()
    );
}

/// The runs of a [`Conformance`] check, every one of them alike: for checks beyond the bytes.
#[derive(Debug)]
pub struct Agreement {
    /// The reference run (`simulate`).
    pub reference: Finished,
    /// The `spawn` runs, one per wait mode, in the order asked for, with their mode.
    pub spawns: Vec<(&'static str, Finished)>,
}

/// "`spawn` writes the same bytes as `simulate`": runs `simulate` (the reference) and then
/// `spawn` in each wait mode asked for, all with the same flags, and asserts that each spawn
/// wrote the reference's files byte for byte ([`assert_same_output`]) and left nothing on the
/// bus.
///
/// ```no_run
/// # use formation_tests::{Conformance, WAIT_MODES};
/// let runs = Conformance::new("cosim/s-curve")
///     .waits(WAIT_MODES)
///     .check(|run| run.scenario("wedge-s-curve").duration(2.0));
/// assert_eq!(runs.spawns.len(), 3);
/// ```
#[must_use = "a conformance check does nothing until `check`"]
pub struct Conformance {
    name: String,
    waits: &'static [&'static str],
    limit: Duration,
    spawn_only: Box<dyn Fn(Run) -> Run>,
}

impl Conformance {
    /// A check named `name` (its runs are `name/simulate` and `name/spawn-MODE`), with `spawn`
    /// in its default wait mode only, each spawn given [`LONGEST_SPAWN`].
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            waits: &["auto"],
            limit: LONGEST_SPAWN,
            spawn_only: Box::new(|run| run),
        }
    }

    /// The wait modes `spawn` runs in, one run each ([`WAIT_MODES`]: all of them).
    pub fn waits(mut self, waits: &'static [&'static str]) -> Self {
        assert!(!waits.is_empty(), "a conformance check needs a spawn run");
        self.waits = waits;
        self
    }

    /// The longest each `spawn` may take before the test fails (its processes killed): for a
    /// run whose own timeouts bound it tighter or looser than [`LONGEST_SPAWN`].
    pub fn within(mut self, limit: Duration) -> Self {
        self.limit = limit;
        self
    }

    /// Flags of `spawn` alone (its timeouts, say), which `simulate` does not take: `add` gives
    /// them to every spawn run.
    pub fn spawn_with(mut self, add: impl Fn(Run) -> Run + 'static) -> Self {
        self.spawn_only = Box::new(add);
        self
    }

    /// Runs the reference and the spawns, each `configure`d alike (`configure` adds the same
    /// flags to a `simulate` and a `spawn` run), and checks every spawn against the reference.
    pub fn check(self, configure: impl Fn(Run) -> Run) -> Agreement {
        let reference = configure(Run::simulate(&format!("{}/simulate", self.name))).run();
        let spawns = self
            .waits
            .iter()
            .map(|&wait| {
                let run = Run::spawn(&format!("{}/spawn-{wait}", self.name));
                let run = (self.spawn_only)(configure(run)).wait(wait);
                let spawn = run.start().wait(self.limit);
                assert_same_output(&reference, &spawn);
                assert_eq!(
                    bus_leftovers(spawn.sim()),
                    Vec::<String>::new(),
                    "spawn --wait {wait} left services on the bus"
                );
                (wait, spawn)
            })
            .collect();
        Agreement { reference, spawns }
    }
}

/// The longest a `spawn` of a conformance check takes by default: far beyond any of the suite's
/// (at most a few tens of seconds on a loaded two-core machine), so that only a hang fails it.
pub const LONGEST_SPAWN: Duration = Duration::from_secs(300);
