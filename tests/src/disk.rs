//! A small disk for the tests of a full disk: a tmpfs of a given size mounted on a directory
//! (needs root), or, where no file system can be mounted, the logs' own simulated disk of that
//! size (`lockstep::log::DISK_BYTES_ENV`, a process's log writes fail past it as on a full
//! disk; forced with `FORMATION_TEST_NO_TMPFS=1`). Unmounted when dropped, a failing test too.

use std::path::{Path, PathBuf};
use std::process::Command;

use lockstep::log::DISK_BYTES_ENV;

/// A directory on which writes fail with `No space left on device` after a number of bytes.
pub struct SmallDisk {
    dir: PathBuf,
    mounted: bool,
    bytes: u64,
}

impl SmallDisk {
    /// A disk of `bytes` on `dir` (created empty): a tmpfs when `mount` can mount one, else the
    /// simulated disk that [`env`](Self::env) gives to a run.
    pub fn new(dir: &Path, bytes: u64) -> Self {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir).expect("create the disk's directory");
        let size = format!("size={}k", bytes.div_ceil(1024));
        let mounted = std::env::var_os("FORMATION_TEST_NO_TMPFS").is_none()
            && Command::new("mount")
                .args(["-t", "tmpfs", "-o", &size, "tmpfs"])
                .arg(dir)
                .stderr(std::process::Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
        eprintln!(
            "small disk of {bytes} bytes on {}: {}",
            dir.display(),
            if mounted {
                "a tmpfs".to_string()
            } else {
                format!("simulated ({}; no tmpfs can be mounted)", DISK_BYTES_ENV)
            }
        );
        Self {
            dir: dir.to_path_buf(),
            mounted,
            bytes,
        }
    }

    /// Its directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The environment variable a run needs for this disk (none on a tmpfs).
    pub fn env(&self) -> Option<(&'static str, String)> {
        (!self.mounted).then(|| (DISK_BYTES_ENV, self.bytes.to_string()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        if self.mounted {
            let ok = Command::new("umount")
                .arg(&self.dir)
                .status()
                .is_ok_and(|s| s.success());
            if !ok {
                // Busy (a process of a failed test still in it): detach it now, freed once idle.
                let _ = Command::new("umount").arg("-l").arg(&self.dir).status();
            }
        }
    }
}
