//! The view in a real browser: a `view` server ([`ViewServer`]) and a headless Chromium dumping
//! the page's DOM ([`DomDump`]), each a process that ends when its guard is dropped (a failing
//! test), and the page's robots and status line read back from the DOM ([`Page`]).
//!
//! Chromium is required: when it cannot be found the test fails saying how to install it (CI
//! installs it), it never passes silently.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::{gate, orchestrator_command, wait_until, LOAD_MARGIN};

/// Chromium's path: `$CHROMIUM`, else `/usr/bin/chromium`; fails the test when there is none.
pub fn chromium() -> PathBuf {
    let path = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    assert!(
        path.is_file(),
        "the browser tests need Chromium at {} (Debian: `sudo apt-get install -y chromium`; .ci/run \
         installs it) or its path in CHROMIUM",
        path.display()
    );
    path
}

/// A process (group) killed when dropped.
struct Owned {
    child: Child,
    done: bool,
}

impl Owned {
    fn start(mut cmd: Command) -> Self {
        use std::os::unix::process::CommandExt as _;
        cmd.stdin(Stdio::null()).process_group(0);
        eprintln!("$ {cmd:?} &");
        Self {
            child: cmd.spawn().expect("the command starts"),
            done: false,
        }
    }

    fn kill(&mut self) {
        if !self.done {
            // SAFETY: kill(2) of the process group of a child this test started.
            unsafe {
                libc::kill(-(self.child.id() as i32), libc::SIGKILL);
            }
            let _ = self.child.wait();
            self.done = true;
        }
    }
}

impl Drop for Owned {
    fn drop(&mut self) {
        self.kill();
    }
}

/// `orchestrator view ARGS` in the background, its URL read from its stdout.
pub struct ViewServer {
    process: Owned,
    /// The page's address, `http://127.0.0.1:PORT/`.
    pub url: String,
    _turn: gate::Shared,
}

impl ViewServer {
    /// Starts `orchestrator view args` with its output in `dir`, and waits (at most 10 s plus
    /// the load margin) for the URL it prints; fails the test, showing its stderr, if it exits
    /// first.
    pub fn start(args: &[&str], dir: &Path) -> Self {
        let turn = gate::shared();
        let (out, err) = (dir.join("view.stdout"), dir.join("view.stderr"));
        let mut cmd = orchestrator_command(&["view"]);
        cmd.args(args)
            .stdout(std::fs::File::create(&out).unwrap())
            .stderr(std::fs::File::create(&err).unwrap());
        let mut process = Owned::start(cmd);
        let url = wait_until(
            "the view to print its URL",
            Duration::from_secs(10) + LOAD_MARGIN,
            || {
                if let Some(status) = process.child.try_wait().unwrap() {
                    process.done = true;
                    panic!(
                        "the view exited ({status}) before serving: {}",
                        std::fs::read_to_string(&err).unwrap_or_default()
                    );
                }
                url_in(&std::fs::read_to_string(&out).unwrap_or_default())
            },
        );
        Self {
            process,
            url,
            _turn: turn,
        }
    }

    /// Process id of the server.
    pub fn pid(&self) -> u32 {
        self.process.child.id()
    }

    /// Sends `signal` to the server and waits at most `deadline` for it to exit.
    pub fn stop(&mut self, signal: libc::c_int, deadline: Duration) -> std::process::ExitStatus {
        // SAFETY: kill(2) of a child this test started.
        unsafe {
            libc::kill(self.pid() as i32, signal);
        }
        let child = &mut self.process.child;
        let status = wait_until("the view to exit", deadline, || child.try_wait().unwrap());
        self.process.done = true;
        status
    }
}

/// The URL of a `view: http://...` line in `stdout`.
pub fn url_in(stdout: &str) -> Option<String> {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("view: "))
        .map(|u| u.trim().to_string())
}

/// The port of a `http://HOST:PORT/...` URL.
pub fn port_of(url: &str) -> u16 {
    url.strip_prefix("http://")
        .and_then(|rest| rest.split('/').next()?.rsplit(':').next()?.parse().ok())
        .unwrap_or_else(|| panic!("no port in {url}"))
}

/// The body of `GET path` from the server of `url` (`http://127.0.0.1:PORT/`), if it answers
/// 200 within a few seconds: for a test that waits for what a view serves.
pub fn http_get(url: &str, path: &str) -> Option<String> {
    use std::io::{Read as _, Write as _};
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], port_of(url)));
    let timeout = Duration::from_secs(5);
    let mut s = std::net::TcpStream::connect_timeout(&addr, timeout).ok()?;
    s.set_read_timeout(Some(timeout)).ok()?;
    write!(
        s,
        "GET {path} HTTP/1.0\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut reply = String::new();
    s.read_to_string(&mut reply).ok()?;
    let (head, body) = reply.split_once("\r\n\r\n")?;
    head.starts_with("HTTP/1.1 200")
        .then(|| body.to_string())
        .or_else(|| head.starts_with("HTTP/1.0 200").then(|| body.to_string()))
}

/// A headless Chromium loading a page and dumping its DOM (`--dump-dom`) once the page's load
/// event fired, which a `hold=MS` parameter of the page delays by `MS` ms.
pub struct DomDump {
    process: Owned,
    out: PathBuf,
    err: PathBuf,
    deadline: Duration,
    _turn: gate::Shared,
}

impl DomDump {
    /// Starts Chromium on `url` (whose `hold` is `hold`), with its profile and output in `dir`.
    pub fn start(url: &str, hold: Duration, dir: &Path) -> Self {
        let turn = gate::shared();
        let name = format!("dom-{}", fastrand::u64(..));
        let (out, err) = (
            dir.join(format!("{name}.html")),
            dir.join(format!("{name}.log")),
        );
        // Chromium's own timeout, beyond the hold: a page that never loads still ends.
        let timeout = hold + Duration::from_secs(15) + LOAD_MARGIN;
        let mut cmd = Command::new(chromium());
        cmd.args([
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
        ])
        .arg(format!(
            "--user-data-dir={}",
            dir.join(format!("{name}-profile")).display()
        ))
        .arg(format!("--timeout={}", timeout.as_millis()))
        .arg("--window-size=1280,800")
        .arg("--dump-dom")
        .arg(url)
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap());
        Self {
            process: Owned::start(cmd),
            out,
            err,
            deadline: timeout + Duration::from_secs(10),
            _turn: turn,
        }
    }

    /// Waits for Chromium to exit and returns the page it dumped.
    pub fn finish(mut self) -> Page {
        let child = &mut self.process.child;
        let status = wait_until("chromium to dump the page", self.deadline, || {
            child.try_wait().unwrap()
        });
        // Its helper processes go with the group.
        self.process.kill();
        let dom = std::fs::read_to_string(&self.out).unwrap_or_default();
        assert!(
            dom.contains("<html"),
            "chromium ({status}) dumped no page ({} bytes): {}",
            dom.len(),
            std::fs::read_to_string(&self.err).unwrap_or_default()
        );
        Page { dom }
    }
}

/// Loads `url` in Chromium, waits `hold` and returns the page.
pub fn dump_dom(url: &str, hold: Duration, dir: &Path) -> Page {
    DomDump::start(url, hold, dir).finish()
}

/// A robot as the page draws it.
#[derive(Debug, Clone, PartialEq)]
pub struct PageRobot {
    /// Robot id.
    pub id: u32,
    /// `x, y, theta` (m, m, rad), as the page holds them.
    pub pose: [f64; 3],
    /// Its leader, if the page draws one.
    pub leader: Option<u32>,
    /// When the page first drew it, ms since the Unix epoch (the browser's clock).
    pub seen_ms: u64,
}

/// A page as Chromium dumped it.
#[derive(Debug)]
pub struct Page {
    /// The DOM, as HTML.
    pub dom: String,
}

/// The value of attribute `name` in the tag text `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    Some(&tag[at..at + tag[at..].find('"')?])
}

impl Page {
    /// The opening tags that start with `start` (`<li class="robot"`).
    fn tags<'a>(&'a self, start: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.dom.match_indices(start).map(|(i, _)| {
            let end = self.dom[i..].find('>').map_or(self.dom.len(), |e| i + e);
            &self.dom[i..end]
        })
    }

    /// Every robot on the page, in its order: the page's list of the robots it draws (on its
    /// canvas), which it keeps for up to 64 robots.
    pub fn robots(&self) -> Vec<PageRobot> {
        self.tags("<li class=\"robot\"")
            .map(|t| {
                let num = |n: &str| -> f64 {
                    attr(t, n)
                        .and_then(|v| v.parse().ok())
                        .unwrap_or_else(|| panic!("robot tag without {n}: {t}"))
                };
                PageRobot {
                    id: num("data-id") as u32,
                    pose: [num("data-x"), num("data-y"), num("data-theta")],
                    leader: attr(t, "data-leader").and_then(|v| v.parse().ok()),
                    seen_ms: num("data-seen-ms") as u64,
                }
            })
            .collect()
    }

    /// The robots whose desired slot the page draws (of its list of robots).
    pub fn slots(&self) -> Vec<u32> {
        self.tags("<li class=\"robot\"")
            .filter(|t| attr(t, "data-slot-x").is_some())
            .filter_map(|t| attr(t, "data-id")?.parse().ok())
            .collect()
    }

    /// Attribute `name` of the element of id `id` (`world`, the canvas; `body` for the body).
    pub fn attr_of(&self, id: &str, name: &str) -> Option<String> {
        let start = if id == "body" {
            "<body".to_string()
        } else {
            format!(" id=\"{id}\"")
        };
        let at = self.dom.find(&start)?;
        let from = if id == "body" {
            at
        } else {
            self.dom[..at].rfind('<')?
        };
        let tag = &self.dom[from..at + self.dom[at..].find('>')?];
        attr(tag, name).map(str::to_string)
    }

    /// The status line's attribute `name` (`data-tick`, `data-first-tick`, `data-robots`).
    pub fn status(&self, name: &str) -> Option<u64> {
        let tag = self.tags("<span id=\"status\"").next()?;
        attr(tag, name)?.parse().ok()
    }

    /// The status line's text.
    pub fn status_text(&self) -> String {
        let Some(i) = self.dom.find("<span id=\"status\"") else {
            return String::new();
        };
        let from = i + self.dom[i..].find('>').map_or(0, |e| e + 1);
        let to = from + self.dom[from..].find('<').unwrap_or(0);
        self.dom[from..to].to_string()
    }
}
