//! `orchestrator view` in a real headless browser (Debian's `chromium`; the tests fail when it
//! is missing): a replay shows the robots where the log puts them, a swarm on the canvas with
//! its followers' errors as a spread, a live view follows a paced
//! run and a join, a view open or killed leaves the run's log byte for byte the same, and bad
//! input is refused with the exit codes of docs/cli.md.

use std::net::TcpListener;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use formation_tests::{
    assert_same_output, bus_leftovers, children_of, chromium, connections_to, deadline_after,
    dump_dom, http_get, orchestrator, orchestrator_within, parse_membership, port_of,
    process_alive, scratch_dir, url_in, wait_until, DomDump, MembershipEvent, Run, ViewServer,
    DEFAULT_STALL, LOAD_MARGIN, STARTUP_TIMEOUT, STOP_GRACE,
};

/// The page's hold (how long Chromium watches before it dumps) in the replay tests.
const REPLAY_HOLD: Duration = Duration::from_millis(500);

fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_millis() as u64
}

#[test]
fn replay_of_the_s_curve_wedge_shows_the_robots_where_the_log_puts_them() {
    chromium();
    let run = Run::simulate("view/replay").run();
    let dir = scratch_dir("view/replay-browser");
    let view = ViewServer::start(&[run.path("").to_str().unwrap()], &dir);
    let rows = run.rows();
    for tick in [0u64, 5000, 12345, 20000] {
        let page = dump_dom(
            &format!(
                "{}?tick={tick}&paused=1&hold={}",
                view.url,
                REPLAY_HOLD.as_millis()
            ),
            REPLAY_HOLD,
            &dir,
        );
        assert_eq!(
            page.status("data-tick"),
            Some(tick),
            "{}",
            page.status_text()
        );
        assert!(
            page.status_text().starts_with(&format!("tick {tick} · ")),
            "{}",
            page.status_text()
        );
        assert_eq!(page.status("data-robots"), Some(3));
        let want: Vec<_> = rows.iter().filter(|r| r.tick == tick).collect();
        let shown = page.robots();
        assert_eq!(shown.len(), 3, "{shown:?}");
        for (s, r) in shown.iter().zip(&want) {
            // The page holds the log's numbers exactly (JSON and JavaScript both print an f64
            // in shortest round-trip form).
            assert_eq!(s.id, r.robot);
            assert_eq!(
                s.pose.map(f64::to_bits),
                [r.state.x, r.state.y, r.state.theta].map(f64::to_bits),
                "robot {} at tick {tick}",
                r.robot
            );
            assert_eq!(s.leader, if r.robot == 0 { None } else { Some(0) });
        }
        assert_eq!(page.slots(), [1, 2], "the followers' slots");
        // Paused, the status line has the replay's own speed (1x: 1000 ticks/s at 1 ms), not
        // zeros.
        assert!(
            page.status_text()
                .ends_with("· 1000 ticks/s · 1.00× real time · paused"),
            "{}",
            page.status_text()
        );
    }
    // Paused at another speed setting: that speed.
    let page = dump_dom(
        &format!(
            "{}?tick=5000&paused=1&speed=5&hold={}",
            view.url,
            REPLAY_HOLD.as_millis()
        ),
        REPLAY_HOLD,
        &dir,
    );
    assert!(
        page.status_text()
            .ends_with("· 5000 ticks/s · 5.00× real time · paused"),
        "{}",
        page.status_text()
    );

    // The error charts: a few readable ticks on each axis, and the steady state (from 2 s on,
    // the y range of that window only) on request, much narrower for the paper's wedge.
    let url = |steady: &str| {
        format!(
            "{}?tick=last&paused=1{steady}&hold={}",
            view.url,
            REPLAY_HOLD.as_millis()
        )
    };
    let full = dump_dom(&url(""), REPLAY_HOLD, &dir);
    let steady = dump_dom(&url("&steady=1"), REPLAY_HOLD, &dir);
    for id in ["chart-sep", "chart-bearing"] {
        let whole = Chart::of(&full.dom, id);
        let late = Chart::of(&steady.dom, id);
        assert!(!whole.steady && late.steady, "{id}: {whole:?} {late:?}");
        for c in [&whole, &late] {
            assert!(
                (3..=8).contains(&c.y_ticks.len()) && (3..=8).contains(&c.x_ticks.len()),
                "{id}: {c:?}"
            );
            assert!(
                c.y_ticks
                    .iter()
                    .all(|t| t.parse::<f64>().is_ok() || t.starts_with('−')),
                "{id}: {c:?}"
            );
        }
        assert!(whole.x_ticks.contains(&"0".to_string()), "{id}: {whole:?}");
        // A few followers: a line each, in its colour, not a spread.
        assert_eq!(whole.series, "robots", "{id}: {whole:?}");
        assert_eq!(whole.ids, [1, 2], "{id}: {whole:?}");
        assert!(
            late.t0 >= 2.0 && whole.t0 == 0.0,
            "{id}: {whole:?} {late:?}"
        );
        assert!(
            late.y_width() * 5.0 < whole.y_width(),
            "{id}: the steady state's y range {} against the whole run's {}",
            late.y_width(),
            whole.y_width()
        );
    }
    // Played from the start at 5 times real time, the page moves on by itself.
    let page = dump_dom(
        &format!("{}?speed=5&hold=1500", view.url),
        REPLAY_HOLD,
        &dir,
    );
    let tick = page.status("data-tick").expect("a tick");
    assert!(tick > 0, "{}", page.status_text());
    assert!(
        page.status_text().ends_with("playing") || tick == 20000,
        "{}",
        page.status_text()
    );
}

/// An error chart of the page, from its data attributes and tick labels.
#[derive(Debug)]
struct Chart {
    y_lo: f64,
    y_hi: f64,
    t0: f64,
    steady: bool,
    y_ticks: Vec<String>,
    x_ticks: Vec<String>,
    /// `robots` (a line per follower) or `spread` (median, worst, 5-95 %).
    series: String,
    /// Its lines' (`polyline`s') classes, `""` for a follower's line.
    lines: Vec<String>,
    /// Its followers' lines' ids.
    ids: Vec<u32>,
}

impl Chart {
    fn of(dom: &str, id: &str) -> Self {
        let at = dom
            .find(&format!("<svg id=\"{id}\""))
            .unwrap_or_else(|| panic!("no chart {id}"));
        let svg = &dom[at..at + dom[at..].find("</svg>").expect("a closed chart")];
        let tag = &svg[..svg.find('>').unwrap()];
        let attr = |name: &str| -> f64 {
            let key = format!(" {name}=\"");
            let from = tag.find(&key).unwrap_or_else(|| panic!("{name} in {tag}")) + key.len();
            tag[from..from + tag[from..].find('"').unwrap()]
                .parse()
                .unwrap()
        };
        let ticks = |class: &str| {
            svg.match_indices(&format!("class=\"{class}\""))
                .map(|(i, _)| {
                    let from = i + svg[i..].find('>').unwrap() + 1;
                    svg[from..from + svg[from..].find('<').unwrap()].to_string()
                })
                .collect::<Vec<_>>()
        };
        let text_attr = |name: &str| -> String {
            let key = format!(" {name}=\"");
            let from = tag.find(&key).unwrap_or_else(|| panic!("{name} in {tag}")) + key.len();
            tag[from..from + tag[from..].find('"').unwrap()].to_string()
        };
        let polylines: Vec<&str> = svg
            .match_indices("<polyline")
            .map(|(i, _)| &svg[i..i + svg[i..].find('>').unwrap()])
            .collect();
        let value_of = |t: &str, name: &str| -> Option<String> {
            let key = format!(" {name}=\"");
            let from = t.find(&key)? + key.len();
            Some(t[from..from + t[from..].find('"')?].to_string())
        };
        Self {
            series: text_attr("data-series"),
            lines: polylines
                .iter()
                .map(|t| value_of(t, "class").unwrap_or_default())
                .collect(),
            ids: polylines
                .iter()
                .filter_map(|t| value_of(t, "data-id")?.parse().ok())
                .collect(),
            y_lo: attr("data-y-lo"),
            y_hi: attr("data-y-hi"),
            t0: attr("data-t0"),
            steady: attr("data-steady") == 1.0,
            y_ticks: ticks("tick y"),
            x_ticks: ticks("tick x"),
        }
    }

    fn y_width(&self) -> f64 {
        self.y_hi - self.y_lo
    }
}

#[test]
fn a_swarm_is_drawn_on_the_canvas_with_its_followers_errors_as_a_spread() {
    chromium();
    // A 400-robot run on every core and a browser drawing it: alone, so that no other test's
    // deadline pays.
    let _alone = formation_tests::exclusive();
    // 400 robots for half a second: a swarm (more than 16 followers, more than 64 robots) that
    // runs and shows in a few seconds.
    let n = 400;
    let run = Run::simulate("view/swarm")
        .robots(n)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.5)
        .run();
    let dir = scratch_dir("view/swarm-browser");
    let view = ViewServer::start(&[run.path("").to_str().unwrap()], &dir);

    // A snapshot is small: by columns, rounded to 1 mm and 1e-4 rad, the followers' errors as
    // their spread only.
    let json = http_get(&view.url, "/api/frame?tick=500").expect("the last tick's snapshot");
    let frame: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(frame["exact"], false, "{json:.300}");
    assert_eq!(frame["id"].as_array().map(Vec::len), Some(n as usize));
    assert!(frame.get("errors").is_none(), "{json:.300}");
    assert_eq!(frame["spread"]["followers"], n - 1);
    assert!(
        json.len() < n as usize * 60,
        "{} bytes for {n} robots",
        json.len()
    );
    let worst = frame["spread"]["sep"]["worst"].as_f64().unwrap();
    let logged: Vec<_> = run.rows().into_iter().filter(|r| r.tick == 500).collect();
    let largest = logged
        .iter()
        .filter_map(|r| r.formation.map(|f| f.separation))
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap();
    // (serde_json's float parsing may be a unit in the last place off.)
    assert!(
        (worst.abs() - largest.abs()).abs() <= 1e-15 * largest.abs(),
        "the worst follower's separation error {worst}, the log's largest {largest}"
    );

    let page = dump_dom(
        &format!(
            "{}?tick=last&paused=1&timing=1&hold={}",
            view.url,
            REPLAY_HOLD.as_millis()
        ),
        REPLAY_HOLD,
        &dir,
    );
    assert_eq!(
        page.status("data-robots"),
        Some(u64::from(n)),
        "{}",
        page.status_text()
    );
    // On the canvas, in its pixels: no element per robot, none listed.
    assert_eq!(
        page.attr_of("world", "data-robots-drawn"),
        Some(n.to_string())
    );
    assert_eq!(
        page.attr_of("world", "data-drawing").as_deref(),
        Some("pixels")
    );
    assert!(page.dom.contains("<canvas id=\"world\""));
    assert_eq!(page.robots(), []);
    assert_eq!(
        page.attr_of("robot-list", "data-omitted"),
        Some(n.to_string())
    );
    assert_eq!(
        page.dom.matches("data-id=").count(),
        0,
        "an element per robot"
    );
    let draw_ms: f64 = page
        .attr_of("body", "data-draw-ms")
        .and_then(|v| v.parse().ok())
        .expect("the page's drawing time");
    eprintln!("{n} robots drawn in {draw_ms} ms");
    // The charts: the median, the worst follower and the 5-95 % band, and a legend saying so.
    for id in ["chart-sep", "chart-bearing"] {
        let chart = Chart::of(&page.dom, id);
        assert_eq!(chart.series, "spread", "{id}: {chart:?}");
        assert_eq!(chart.lines, ["median", "worst"], "{id}: {chart:?}");
        assert!(chart.ids.is_empty(), "{id}: {chart:?}");
        assert!((3..=8).contains(&chart.y_ticks.len()), "{id}: {chart:?}");
        assert!(
            chart.y_lo <= worst.min(0.0) && worst.max(0.0) <= chart.y_hi || id != "chart-sep",
            "{id}: the worst follower's {worst} outside {chart:?}"
        );
    }
    assert_eq!(page.dom.matches("<polygon class=\"band\"").count(), 2);
    let legend = &page.dom[page.dom.find("<div id=\"legend\"").unwrap()..];
    let legend = &legend[..legend.find("</div>").unwrap()];
    for says in [
        "median of the followers",
        "worst follower (largest |error|) at each tick",
        "5–95 % of the followers",
        &format!("{n} robots"),
    ] {
        assert!(legend.contains(says), "{says:?} not in {legend}");
    }

    // The pixels: each of the palette's colours is on the canvas, in the bodies of the robots
    // of its ids, where the log has robots.
    let png = run.path("swarm.png");
    let out = orchestrator_within(
        &[
            "view",
            run.path("").to_str().unwrap(),
            "--screenshot",
            png.to_str().unwrap(),
            "--at",
            "500",
        ],
        Duration::from_secs(60) + LOAD_MARGIN,
    );
    assert!(out.success(), "{}", out.stderr);
    let (info, pixels) = read_png(&png);
    let channels = info.line_size / info.width as usize;
    let drawing_width = 860;
    let mut found = [0usize; formation_tests::ROBOT_PALETTE.len()];
    let colours: Vec<[u8; 3]> = (0..found.len() as u32)
        .map(|id| {
            let c = formation_tests::robot_colour(id);
            [c.0, c.1, c.2]
        })
        .collect();
    let mut drawn = (usize::MAX, 0usize);
    for y in 0..info.height as usize {
        for x in 0..drawing_width {
            let at = y * info.line_size + x * channels;
            if let Some(c) = colours.iter().position(|c| pixels[at..at + 3] == c[..]) {
                found[c] += 1;
                drawn = (drawn.0.min(y), drawn.1.max(y));
            }
        }
    }
    assert!(
        found.iter().all(|&k| k >= 20),
        "pixels of each robot colour: {found:?} in {}",
        png.display()
    );
    // The swarm spans the drawing's height as the log's y range (fitted with the trails').
    assert!(
        drawn.1 - drawn.0 > 100,
        "robots drawn in rows {drawn:?} only"
    );
}

#[test]
fn a_screenshot_of_a_replay_is_written_by_the_view_itself() {
    chromium();
    let run = Run::simulate("view/shot").duration(4.0).run();
    let png = run.path("view.png");
    let dir = run.path("");
    let out = orchestrator_within(
        &[
            "view",
            dir.to_str().unwrap(),
            "--screenshot",
            png.to_str().unwrap(),
            "--at",
            "2000",
            "--window",
            "1280x800",
        ],
        Duration::from_secs(60) + LOAD_MARGIN,
    );
    assert!(out.success(), "{}", out.stderr);
    let (info, pixels) = read_png(&png);
    assert_eq!((info.width, info.height), (1280, 800));
    let channels = info.line_size / info.width as usize;

    // Each robot's body is drawn in its colour (opaque; trails and links are drawn faded);
    // where those pixels are, in the drawing (left of the charts), is where the log puts the
    // robots at that tick, through one scale and offset (the y axis up): fitted to the three,
    // the pixels sit within a few of the fit.
    // The figures' colours (`orchestrator::palette`), which the page gets from the server.
    let colours = [0, 1, 2].map(|id| {
        let c = formation_tests::robot_colour(id);
        [c.0, c.1, c.2]
    });
    assert_eq!(colours[0], [0x00, 0x72, 0xb2]);
    let drawing_width = 860;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let seen: Vec<(f64, f64)> = colours
        .iter()
        .enumerate()
        .map(|(id, colour)| {
            let (mut xs, mut ys) = (Vec::new(), Vec::new());
            for y in 0..info.height as usize {
                for x in 0..drawing_width {
                    let at = y * info.line_size + x * channels;
                    if pixels[at..at + 3] == colour[..] {
                        xs.push(x as f64);
                        ys.push(y as f64);
                    }
                }
            }
            assert!(
                xs.len() >= 30,
                "robot {id}: {} pixels of its colour",
                xs.len()
            );
            (median(xs), median(ys))
        })
        .collect();
    let rows: Vec<_> = run.rows().into_iter().filter(|r| r.tick == 2000).collect();
    let world: Vec<(f64, f64)> = rows.iter().map(|r| (r.state.x, r.state.y)).collect();
    let mean = |v: &[(f64, f64)]| {
        let n = v.len() as f64;
        (
            v.iter().map(|p| p.0).sum::<f64>() / n,
            v.iter().map(|p| p.1).sum::<f64>() / n,
        )
    };
    let (wm, sm) = (mean(&world), mean(&seen));
    let (mut num, mut den) = (0.0, 0.0);
    for (w, s) in world.iter().zip(&seen) {
        num += (w.0 - wm.0) * (s.0 - sm.0) - (w.1 - wm.1) * (s.1 - sm.1);
        den += (w.0 - wm.0).powi(2) + (w.1 - wm.1).powi(2);
    }
    let k = num / den;
    assert!(k > 5.0, "{k} pixels per metre: {seen:?} for {world:?}");
    for (id, (w, s)) in world.iter().zip(&seen).enumerate() {
        let fit = (sm.0 + k * (w.0 - wm.0), sm.1 - k * (w.1 - wm.1));
        let off = (fit.0 - s.0).hypot(fit.1 - s.1);
        assert!(
            off < 5.0,
            "robot {id} drawn at {s:?}, {off:.1} px from where the log puts it ({fit:?}) in {}",
            png.display()
        );
    }

    // Without a browser, the screenshot fails naming what is missing.
    let none = Run::simulate("view/shot-none").duration(0.01);
    let none = none.run();
    let out = formation_tests::orchestrator_command(&[
        "view",
        none.path("").to_str().unwrap(),
        "--screenshot",
        none.path("x.png").to_str().unwrap(),
    ])
    .env("CHROMIUM", "/nonexistent/chromium")
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("CHROMIUM=/nonexistent/chromium is not a file"),
        "{err}"
    );
}

#[test]
fn a_live_view_follows_a_paced_run_and_shows_a_joiner_within_a_second() {
    chromium();
    let mut bg = Run::spawn("view/live")
        .unchecked()
        .realtime(1.0)
        .arg("--duration", "inf")
        .wait("block")
        .flag("--view")
        .start();
    let sim = bg.sim().to_string();
    let url = wait_until(
        "spawn --view to print the view's URL",
        Duration::from_secs(20),
        || url_in(&bg.stdout_so_far()),
    );
    let dir = scratch_dir("view/live-browser");

    // The page watches for 10 s; a follower joins once it is watching (a join takes its
    // agent's start, a second or two on a loaded machine).
    let hold = Duration::from_secs(10);
    let watching = DomDump::start(&format!("{url}?hold={}", hold.as_millis()), hold, &dir);
    wait_for_the_page(&url);
    let add = orchestrator(&[
        "add-follower",
        "--sim",
        &sim,
        "--leader",
        "2",
        "--bearing",
        "-120",
    ]);
    assert!(add.success(), "{}", add.stderr);
    let answered_ms = now_ms();
    let page = watching.finish();

    let (first, last) = (
        page.status("data-first-tick").expect("a first tick"),
        page.status("data-tick").expect("a tick"),
    );
    assert!(
        last > first + 1000,
        "the ticks advanced only from {first} to {last} in {hold:?} at real time"
    );
    let text = page.status_text();
    assert!(
        text.contains("4 robots") && text.contains("ticks/s") && text.contains("real time"),
        "{text}"
    );
    let robots = page.robots();
    let joiner = robots
        .iter()
        .find(|r| r.id == 3)
        .unwrap_or_else(|| panic!("robot 3 is not on the page: {robots:?}"));
    assert_eq!(joiner.leader, Some(2));
    assert!(
        joiner.seen_ms <= answered_ms + 1000,
        "robot 3 appeared {} ms after add-follower said it joined",
        joiner.seen_ms - answered_ms
    );

    bg.signal(libc::SIGINT);
    let out = bg.wait(STOP_GRACE * 4 + LOAD_MARGIN);
    assert_eq!(out.code(), Some(130));
    // The join is logged with its leader and slot, for replay and plot.
    let members = parse_membership(&out.file("membership.csv")).unwrap();
    assert_eq!(members.len(), 1, "{members:?}");
    let m = members[0];
    assert_eq!((m.robot, m.event), (3, MembershipEvent::Joined));
    assert!(
        first < m.tick,
        "the page showed its first tick, {first}, only after the join at tick {}",
        m.tick
    );
    let slot = m.slot.unwrap();
    assert_eq!((slot.leader, slot.separation), (2, 2.0));
    assert!((slot.bearing + 120f64.to_radians()).abs() < 1e-12);
    let data = formation_tests::RunData::read(&out.path("")).unwrap();
    let r3 = data.robots.iter().find(|r| r.id == 3).unwrap();
    assert_eq!(r3.label(), "robot 3 (follower of 2)");
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());

    // Its replay has the joiner from its join on, following robot 2, with its slot.
    let view = ViewServer::start(&[out.path("").to_str().unwrap()], &dir);
    let at = |tick: u64| {
        dump_dom(
            &format!(
                "{}?tick={tick}&paused=1&hold={}",
                view.url,
                REPLAY_HOLD.as_millis()
            ),
            REPLAY_HOLD,
            &dir,
        )
    };
    let before = at(m.tick - 1);
    assert_eq!(before.robots().len(), 3, "{:?}", before.robots());
    let after = at(m.tick);
    let ids: Vec<_> = after.robots().iter().map(|r| (r.id, r.leader)).collect();
    assert_eq!(ids, [(0, None), (1, Some(0)), (2, Some(0)), (3, Some(2))]);
    assert_eq!(after.slots(), [1, 2, 3], "the followers' slots");
}

/// Waits until a browser has the live page of the view at `url` open and watching: the page
/// keeps two connections open, its `hold` image and its stream of frames (after a couple of
/// requests on a third, which it may keep too).
fn wait_for_the_page(url: &str) {
    let port = port_of(url);
    // Chromium's start and the page's load: the DomDump's own deadline.
    wait_until(
        "the browser to open the live page",
        deadline_after(Duration::from_secs(15)),
        || (connections_to(port) >= 2).then_some(()),
    );
}

/// The view process `spawn --view` started.
fn view_child(orchestrator: u32) -> u32 {
    wait_until(
        "the view child of spawn --view",
        Duration::from_secs(10),
        || {
            children_of(orchestrator)
                .into_iter()
                .find(|(_, c)| c == "orchestrator")
                .map(|(p, _)| p)
        },
    )
}

#[test]
fn a_live_view_open_or_killed_leaves_the_log_byte_for_byte_the_same() {
    chromium();
    let paced = |name: &str| Run::spawn(name).duration(3.0).realtime(1.0).wait("block");
    let without = paced("view/same-without").run();

    // A browser watching the whole run.
    let mut bg = paced("view/same-with").flag("--view").start();
    let url = wait_until("the view's URL", Duration::from_secs(20), || {
        url_in(&bg.stdout_so_far())
    });
    let dir = scratch_dir("view/same-browser");
    let watching = DomDump::start(&format!("{url}?hold=2000"), Duration::from_secs(2), &dir);
    let with = bg.wait(Duration::from_secs(3) + STOP_GRACE * 4 + LOAD_MARGIN * 2);
    let page = watching.finish();
    assert!(page.status("data-tick").is_some(), "{}", page.status_text());

    // A view killed mid-run, a browser on it.
    let mut bg = paced("view/same-killed").flag("--view").start();
    let url = wait_until("the view's URL", Duration::from_secs(20), || {
        url_in(&bg.stdout_so_far())
    });
    let view = view_child(bg.pid());
    let watching = DomDump::start(&format!("{url}?hold=3000"), Duration::from_secs(3), &dir);
    // Mid-run (1 s of the 3), with the browser on the page.
    wait_for_the_page(&url);
    bg.wait_for_tick(1000, DEFAULT_STALL);
    // SAFETY: kill(2) of the view process this test's run started.
    unsafe {
        libc::kill(view as i32, libc::SIGKILL);
    }
    wait_until("the view to die", Duration::from_secs(5), || {
        (!process_alive(view)).then_some(())
    });
    let killed = bg.wait(Duration::from_secs(3) + STOP_GRACE * 4 + LOAD_MARGIN * 2);
    drop(watching);

    // A view open, and a view killed, leave every file of the run as it is without one.
    assert_same_output(&without, &with);
    assert_same_output(&without, &killed);
}

#[test]
fn bad_input_is_refused_with_the_readmes_exit_codes() {
    // A directory without a trajectory: bad input.
    let empty = scratch_dir("view/bad-empty");
    let out = orchestrator(&["view", empty.to_str().unwrap()]);
    assert_eq!(out.code(), Some(2), "{}", out.stderr);
    assert!(
        out.stderr
            .contains("trajectory.csv: cannot read the run's trajectory"),
        "{}",
        out.stderr
    );
    // Neither a directory nor a simulation.
    let out = orchestrator(&["view"]);
    assert_eq!(out.code(), Some(2), "{}", out.stderr);

    // A port in use: the view cannot start.
    let run = Run::simulate("view/bad-port").duration(0.01).run();
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = orchestrator(&["view", run.path("").to_str().unwrap(), "--listen", &addr]);
    assert_eq!(out.code(), Some(1), "{}", out.stderr);
    assert!(
        out.stderr
            .contains(&format!("--listen {addr}: cannot listen there")),
        "{}",
        out.stderr
    );

    // A simulation that does not exist.
    let sim = formation_tests::sim_name("view-none");
    let out = orchestrator(&["view", "--sim", &sim]);
    assert_eq!(out.code(), Some(1), "{}", out.stderr);
    assert!(
        out.stderr
            .contains(&format!("no simulation named `{sim}` is running")),
        "{}",
        out.stderr
    );
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

#[test]
fn a_view_server_stops_on_ctrl_c_with_the_interrupted_code() {
    let run = Run::simulate("view/stop").duration(0.1).run();
    let dir = scratch_dir("view/stop-server");
    let mut view = ViewServer::start(&[run.path("").to_str().unwrap()], &dir);
    let status = view.stop(libc::SIGINT, STOP_GRACE + LOAD_MARGIN);
    assert_eq!(status.code(), Some(130), "{status}");
}

#[test]
fn a_view_left_open_lets_go_of_the_bus_when_its_run_ends_and_shows_the_next() {
    chromium();
    let first = Run::spawn("view/open")
        .duration(2.0)
        .realtime(1.0)
        .wait("block");
    let sim = first.sim_name().to_string();
    let out = first.dir().join("out");
    let mut bg = first.start();
    let dir = scratch_dir("view/open-server");
    wait_until(
        "the run's measurements and scenario.toml",
        Duration::from_secs(20),
        || {
            (bus_leftovers(&sim)
                .iter()
                .any(|l| l.ends_with("/measurements"))
                && out.join("scenario.toml").exists())
            .then_some(())
        },
    );
    let view = ViewServer::start(&["--sim", &sim, "--out", out.to_str().unwrap()], &dir);
    bg.wait(Duration::from_secs(2) + STOP_GRACE * 4 + LOAD_MARGIN * 2);
    // The view is still serving, but nothing of it or of the run is left on the bus ...
    wait_until(
        "the view to let go of the ended run's bus",
        Duration::from_secs(2) + LOAD_MARGIN,
        || bus_leftovers(&sim).is_empty().then_some(()),
    );
    assert!(process_alive(view.pid()));
    // ... so the name is free for the next run, which the view shows.
    let mut next = Run::spawn("view/open-next")
        .sim(&sim)
        .duration(4.0)
        .realtime(1.0)
        .wait("block")
        .start();
    // The view has found the next run: it serves a frame of it (a run going, not the first
    // one's last), within its look for a new run (every 0.5 s) once the run is going.
    let reopen = Duration::from_millis(500);
    wait_until(
        "the view to serve a frame of the next run",
        deadline_after(STARTUP_TIMEOUT + reopen),
        || {
            http_get(&view.url, "/api/frame")
                .filter(|f| f.contains("\"ended\":false"))
                .map(|_| ())
        },
    );
    let page = dump_dom(
        &format!("{}?hold=1000", view.url),
        Duration::from_secs(1),
        &dir,
    );
    let tick = page.status("data-tick").expect("the next run on the page");
    assert!(tick > 0 && tick < 4000, "{}", page.status_text());
    next.wait(Duration::from_secs(4) + STOP_GRACE * 4 + LOAD_MARGIN * 2);
    drop(view);
    assert_eq!(bus_leftovers(&sim), Vec::<String>::new());
}

/// A PNG's frame info and pixels.
fn read_png(path: &std::path::Path) -> (png::OutputInfo, Vec<u8>) {
    let decoder = png::Decoder::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    );
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    (info, pixels)
}
