//! The bus belongs to the user who started the simulation: every shared-memory segment and
//! file iceoryx2 makes for it is the user's own and closed to other users (docs/hosts.md, "Security").

use std::collections::BTreeSet;
use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};

use formation_tests::{bus_leftovers, Run, DEFAULT_STALL};

/// Every entry under the places iceoryx2 keeps its state, recursively.
fn bus_entries() -> BTreeSet<PathBuf> {
    fn walk(p: &Path, out: &mut BTreeSet<PathBuf>) {
        let Ok(dir) = std::fs::read_dir(p) else {
            return;
        };
        for e in dir.flatten() {
            let path = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p == Path::new("/dev/shm") && !name.starts_with("iox2_") {
                continue;
            }
            if path.is_dir() {
                walk(&path, out);
            }
            out.insert(path);
        }
    }
    let mut out = BTreeSet::new();
    walk(Path::new("/dev/shm"), &mut out);
    walk(Path::new("/tmp/iceoryx2"), &mut out);
    out
}

#[test]
fn the_bus_of_a_simulation_is_closed_to_other_users() {
    let run = Run::spawn("security")
        .robots(3)
        .duration(f64::INFINITY)
        .realtime(1.0)
        .unchecked();
    let before = bus_entries();
    let mut bg = run.start();
    // Once ticks are logged, every process has made its ports: the whole bus of the run is
    // there.
    bg.wait_for_tick(1, DEFAULT_STALL);
    let during = bus_entries();
    let me = unsafe { libc::geteuid() };
    let new: Vec<&PathBuf> = during.difference(&before).collect();
    assert!(
        new.iter().any(|p| p.starts_with("/dev/shm")),
        "the simulation made shared-memory segments: {new:?}"
    );
    for p in &new {
        let Ok(meta) = std::fs::symlink_metadata(p) else {
            continue; // gone in the meantime
        };
        let mode = meta.permissions().mode() & 0o777;
        assert_eq!(
            meta.uid(),
            me,
            "{} belongs to uid {}",
            p.display(),
            meta.uid()
        );
        assert_eq!(
            mode & 0o007,
            0,
            "{} is open to other users (mode {mode:o})",
            p.display()
        );
        if meta.is_file() {
            assert_eq!(
                mode & 0o077,
                0,
                "{} is open to the group or others (mode {mode:o})",
                p.display()
            );
        }
    }
    eprintln!(
        "{} new entries, all the user's own, none open to others",
        new.len()
    );
    bg.signal(libc::SIGINT);
    assert_eq!(
        bg.wait(std::time::Duration::from_secs(20)).code(),
        Some(130)
    );
    assert_eq!(bus_leftovers(bg.sim()), Vec::<String>::new());
}
