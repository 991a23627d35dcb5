//! A headless Chromium for `view --screenshot`: found on the `PATH` (or `$CHROMIUM`), run in its
//! own process group with a deadline, killed if it overstays.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{anyhow, Context as _};

/// `WIDTHxHEIGHT`, each 100 to 8000 pixels.
pub fn parse_window(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT (say 1280x800)"))?;
    let n = |v: &str| -> Result<u32, String> {
        match v.parse::<u32>() {
            Ok(n) if (100..=8000).contains(&n) => Ok(n),
            _ => Err(format!("`{v}` is not a number of pixels from 100 to 8000")),
        }
    };
    Ok((n(w)?, n(h)?))
}

/// The Chromium binary.
pub struct Chromium {
    /// Its path.
    pub path: PathBuf,
}

impl Chromium {
    /// `$CHROMIUM`, else `chromium` or `chromium-browser` on the `PATH`, else
    /// `/usr/bin/chromium`; an error saying how to install it when there is none.
    pub fn find() -> anyhow::Result<Self> {
        if let Some(p) = std::env::var_os("CHROMIUM") {
            let path = PathBuf::from(p);
            return if path.is_file() {
                Ok(Self { path })
            } else {
                Err(anyhow!("CHROMIUM={} is not a file", path.display()))
            };
        }
        let path_dirs = std::env::var_os("PATH").unwrap_or_default();
        let found = std::env::split_paths(&path_dirs)
            .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
            .chain([PathBuf::from("/usr/bin/chromium")])
            .find(|p| p.is_file());
        found.map(|path| Self { path }).ok_or_else(|| {
            anyhow!(
                "cannot find chromium (looked for `chromium` and `chromium-browser` on PATH and /usr/bin/chromium): install it (`apt-get install chromium`) or set CHROMIUM to its path"
            )
        })
    }

    fn command(&self, window: (u32, u32), wait: Duration) -> Command {
        let mut c = Command::new(&self.path);
        c.args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
            "--hide-scrollbars",
        ])
        .arg(format!("--window-size={},{}", window.0, window.1))
        .arg(format!("--timeout={}", wait.as_millis()))
        .stdin(Stdio::null());
        c
    }

    /// Loads `url` and writes what it shows to `png`; waits at most `deadline`.
    pub fn screenshot(
        &self,
        url: &str,
        png: &Path,
        window: (u32, u32),
        deadline: Duration,
    ) -> anyhow::Result<()> {
        let png = std::path::absolute(png)
            .with_context(|| format!("--screenshot {}: not a path", png.display()))?;
        let _ = std::fs::remove_file(&png);
        let profile = tempdir()?;
        let mut c = self.command(window, deadline / 2);
        c.arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--screenshot={}", png.display()))
            .arg(url)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let out = run_within(c, deadline);
        let _ = std::fs::remove_dir_all(&profile);
        let out = out?;
        if !png.is_file() {
            return Err(anyhow!(
                "chromium wrote no screenshot to {} ({}): {}",
                png.display(),
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(())
    }
}

/// A fresh directory for Chromium's profile.
fn tempdir() -> anyhow::Result<PathBuf> {
    let d = std::env::temp_dir().join(format!(
        "formation-view-chromium-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    ));
    std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
    Ok(d)
}

/// Runs `c` in its own process group; kills the group if it is not done within `deadline`.
fn run_within(mut c: Command, deadline: Duration) -> anyhow::Result<std::process::Output> {
    use std::os::unix::process::CommandExt as _;
    c.process_group(0);
    let child = c.spawn().context("cannot start chromium")?;
    let pid = child.id() as libc::pid_t;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(deadline) {
        Ok(out) => {
            // Chromium's helpers may outlive it: the group goes too.
            // SAFETY: kill(2) on the process group of our own child.
            unsafe { libc::kill(-pid, libc::SIGKILL) };
            out.context("chromium failed")
        }
        Err(_) => {
            // SAFETY: as above.
            unsafe { libc::kill(-pid, libc::SIGKILL) };
            Err(anyhow!(
                "chromium did not finish within {} s",
                deadline.as_secs_f64()
            ))
        }
    }
}
