//! The files of the run's logs: [`LogFile`], buffered, names its path in every error, and
//! writes to a disk of [`DISK_BYTES_ENV`] bytes when that is set (the tests of a full disk).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::write::RunLog;

/// A log file, buffered, that names itself in every error: `cannot write out/trajectory.csv: No
/// space left on device`, never a bare `No space left on device` that leaves the user to guess
/// which output failed.
pub struct LogFile {
    out: BufWriter<Disk>,
    path: PathBuf,
}

/// The environment variable that gives the logs of a process a disk of that many bytes: once
/// they have written as many in all, every write fails as on a full disk (`No space left on
/// device`), after writing the part that fits. For the tests of a full disk where no small
/// file system can be mounted (not root); unset, the logs write to the real disk only.
pub const DISK_BYTES_ENV: &str = "FORMATION_TEST_LOG_DISK_BYTES";

/// What is left of the [`DISK_BYTES_ENV`] disk, if one is set.
fn disk_left() -> Option<&'static std::sync::atomic::AtomicU64> {
    static LEFT: std::sync::OnceLock<Option<std::sync::atomic::AtomicU64>> =
        std::sync::OnceLock::new();
    LEFT.get_or_init(|| {
        let bytes = std::env::var(DISK_BYTES_ENV).ok()?.parse().ok()?;
        Some(std::sync::atomic::AtomicU64::new(bytes))
    })
    .as_ref()
}

/// A log's file, on the [`DISK_BYTES_ENV`] disk when one is set.
struct Disk(File);

impl Write for Disk {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let Some(left) = disk_left() else {
            return self.0.write(buf);
        };
        use std::sync::atomic::Ordering::SeqCst;
        let fits = (buf.len() as u64).min(left.load(SeqCst)) as usize;
        if fits == 0 && !buf.is_empty() {
            return Err(io::Error::from_raw_os_error(ENOSPC));
        }
        let n = self.0.write(&buf[..fits])?;
        left.fetch_sub(n as u64, SeqCst);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

/// `ENOSPC` (No space left on device) on Linux.
pub(super) const ENOSPC: i32 = 28;

impl LogFile {
    /// Creates (or truncates) the file at `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| named("cannot create", path, e))?;
        Ok(Self {
            out: BufWriter::new(Disk(file)),
            path: path.to_path_buf(),
        })
    }

    /// Where it is.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `e` with what was done to which file.
fn named(doing: &str, path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{doing} {}: {e}", path.display()))
}

impl Write for LogFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out
            .write(buf)
            .map_err(|e| named("cannot write", &self.path, e))
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.out
            .write_all(buf)
            .map_err(|e| named("cannot write", &self.path, e))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out
            .flush()
            .map_err(|e| named("cannot write", &self.path, e))
    }
}

impl RunLog<LogFile> {
    /// Creates `trajectory` and `adaptation` and, if given, `link` and `warnings`, and starts the
    /// logs in them.
    pub fn create(
        trajectory: &Path,
        adaptation: &Path,
        link: Option<&Path>,
        warnings: Option<&Path>,
    ) -> io::Result<Self> {
        let mut log = Self::new(LogFile::create(trajectory)?, LogFile::create(adaptation)?)?;
        if let Some(p) = link {
            log = log.with_link(LogFile::create(p)?)?;
        }
        if let Some(p) = warnings {
            log = log.with_warnings(LogFile::create(p)?)?;
        }
        Ok(log)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_names_its_file() {
        // /dev/full takes the open and refuses every write with ENOSPC.
        let full = Path::new("/dev/full");
        let e = RunLog::create(full, full, None, None)
            .err()
            .expect("a full device");
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(e.to_string().starts_with("cannot write /dev/full: "), "{e}");
        let e = LogFile::create(Path::new("/no/such/dir/t.csv"))
            .err()
            .unwrap();
        assert!(
            e.to_string()
                .starts_with("cannot create /no/such/dir/t.csv: "),
            "{e}"
        );
    }

    #[test]
    fn a_set_disk_size_fails_the_writes_beyond_it() {
        // Only this test sets it, and only in a child process: the disk is the process's.
        if std::env::var_os("DISK_CHILD").is_none() {
            let exe = std::env::current_exe().unwrap();
            let st = std::process::Command::new(exe)
                .args([
                    "--exact",
                    "log::file::tests::a_set_disk_size_fails_the_writes_beyond_it",
                ])
                .env("DISK_CHILD", "1")
                .env(DISK_BYTES_ENV, "100")
                .status()
                .unwrap();
            assert!(st.success());
            return;
        }
        let p = std::env::temp_dir().join(format!("disk-{}.csv", std::process::id()));
        let mut f = LogFile::create(&p).unwrap();
        f.write_all(&[b'x'; 60]).unwrap();
        f.flush().unwrap();
        let e = f
            .write_all(&[b'y'; 60])
            .and_then(|()| f.flush())
            .unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(e.to_string().contains("No space left on device"), "{e}");
        drop(f);
        assert_eq!(std::fs::read(&p).unwrap().len(), 100);
        let _ = std::fs::remove_file(&p);
    }
}
