//! `orchestrator plot` and `orchestrator report` as a user runs them.

use std::collections::BTreeMap;
use std::time::Duration;

use formation_tests::{
    chromium, dump_dom, http_get, orchestrator, read, robot_colour, scratch_dir, Run, ViewServer,
    BUILTIN_SCENARIOS, FIGURES, ROBOT_PALETTE,
};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

fn assert_figures(dir: &std::path::Path) {
    for fig in FIGURES {
        let png = std::fs::read(dir.join(format!("plots/{fig}.png"))).unwrap();
        assert!(png.len() > 10_000, "{fig}.png is {} bytes", png.len());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png signature");
        assert_eq!(
            &png[png.len() - 8..png.len() - 4],
            b"IEND",
            "{fig}.png ends with IEND"
        );
        let svg = read(&dir.join(format!("plots/{fig}.svg")));
        assert!(
            svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
            "{fig}.svg is an SVG"
        );
        assert!(
            svg.contains("robot 0") || svg.contains("robot 1"),
            "{fig}.svg names the robots"
        );
    }
}

#[test]
fn plot_writes_every_figure_as_png_and_svg() {
    let run = Run::simulate("plot/run").duration(2.0).run();
    let out = orchestrator(&["plot", s(&run.out)]);
    assert!(out.success());
    assert_figures(&run.out);
    // --plot on simulate does the same.
    let again = Run::simulate("plot/again")
        .duration(1.0)
        .flag("--plot")
        .run();
    assert_figures(&again.out);
}

#[test]
fn plot_refuses_a_missing_or_malformed_log_clearly() {
    let dir = scratch_dir("plot-bad");
    let out = orchestrator(&["plot", s(&dir.join("nothing"))]);
    assert_eq!(out.code(), Some(1));
    let err = &out.stderr;
    assert!(
        err.contains("nothing/trajectory.csv") && err.contains("cannot read"),
        "{err}"
    );

    let bad = dir.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(
        bad.join("trajectory.csv"),
        "tick,t,robot,x,y,theta,v,omega,u_r,u_l,sep_err,bearing_err,e1,e2,e3\n0,0,0,1,2,3\n",
    )
    .unwrap();
    let out = orchestrator(&["plot", s(&bad)]);
    assert_eq!(out.code(), Some(1));
    let err = &out.stderr;
    assert!(
        err.contains("bad/trajectory.csv: line 2: 6 cells, expected 15"),
        "{err}"
    );
}

#[test]
fn report_has_a_row_per_experiment_and_follower() {
    let dir = scratch_dir("report");
    let out = orchestrator(&["report", "--out", s(&dir), "--duration", "1"]);
    assert!(out.success());
    let md = read(&dir.join("report.md"));
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| wedge-")).collect();
    // 2 references x 3 variants x 2 followers.
    assert_eq!(rows.len(), 12, "{md}");
    for reference in ["wedge-right-angle", "wedge-s-curve"] {
        for variant in ["full controller", "no NN, no robust term", "no load change"] {
            for robot in [1, 2] {
                let prefix = format!("| {reference} | {variant} | {robot} |");
                assert!(
                    rows.iter().any(|r| r.starts_with(&prefix)),
                    "no row {prefix}"
                );
            }
        }
    }
    assert!(md.contains("## What the numbers show"));
    assert!(dir
        .join("wedge-s-curve-no-nn/plots/separation.png")
        .exists());

    // The lossy-link table: delay x drop, the perfect link first. (That the error grows with the
    // delay over the whole run is `links.rs`'s test; this one-second run is all transient.)
    let links = &md[md.find("## Lossy links").expect("a lossy-link section")..];
    let cells: Vec<Vec<&str>> = links
        .lines()
        .filter(|l| l.starts_with("| ") && l.chars().nth(2).is_some_and(|c| c.is_ascii_digit()))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(cells.len(), 5 * 3, "{links}");
    assert_eq!((cells[0][0], cells[0][2], cells[0][7]), ("0", "0", "1.00"));
    for row in &cells {
        for cell in &row[3..] {
            let v: f64 = cell
                .parse()
                .unwrap_or_else(|_| panic!("`{cell}` in {row:?}"));
            assert!(v.is_finite() && v > 0.0, "{row:?}");
        }
    }
    assert!(links.contains("Reading: "), "{links}");
}

/// The header of `trajectory.csv`.
const HEADER: &str = "tick,t,robot,x,y,theta,v,omega,u_r,u_l,sep_err,bearing_err,e1,e2,e3";

/// A run directory holding a `trajectory.csv` of `rows` (after the header), and no scenario.
fn log_dir(name: &str, rows: &[&str]) -> std::path::PathBuf {
    let dir = scratch_dir(name);
    let text = std::iter::once(HEADER)
        .chain(rows.iter().copied())
        .map(|l| format!("{l}\n"))
        .collect::<String>();
    std::fs::write(dir.join("trajectory.csv"), text).unwrap();
    dir
}

/// Issue 15: a log's numbers come from a file, which may hold anything finite. A time of 1e300
/// once overflowed a capacity (a panic) and a value of ±1e308 sent the axis ticks into an
/// endless loop; every figure is drawn, and a non-finite number is refused by file, line and
/// column.
#[test]
fn plots_draw_any_finite_data_and_refuse_the_rest() {
    let deadline = formation_tests::deadline_after(std::time::Duration::from_secs(20));
    for (name, rows) in [
        (
            "plot-hostile/late",
            [
                "0,0,0,-1,0,0,0,0,1,1,,,0,0,0",
                "18446744073709551615,1e300,0,-1,0,0,0,0,1,1,,,0,0,0",
                "18446744073709551615,1e300,1,2,1,0,0,0,1,1,0.5,0.1,0,0,0",
            ],
        ),
        (
            "plot-hostile/huge",
            [
                "0,0,0,1e308,-1e308,1e308,0,0,1e308,-1e308,,,1e308,-1e308,0",
                "1,0.001,0,-1e308,1e308,0,0,0,-1e308,1e308,,,0,0,1e308",
                "1,0.001,1,1e-320,5e-324,0,0,0,0,0,-1e308,1e308,0,0,0",
            ],
        ),
    ] {
        let dir = log_dir(name, &rows);
        // With a scenario, the reference path is drawn too: up to the last tick logged.
        std::fs::write(dir.join("scenario.toml"), BUILTIN_SCENARIOS[0].1).unwrap();
        let out = formation_tests::orchestrator_within(&["plot", s(&dir)], deadline);
        assert!(out.success(), "{name}: {}", out.stderr);
        for fig in FIGURES {
            assert!(
                dir.join(format!("plots/{fig}.png")).exists(),
                "{name}: {fig}"
            );
            let svg = read(&dir.join(format!("plots/{fig}.svg")));
            assert!(svg.trim_end().ends_with("</svg>"), "{name}: {fig}.svg");
        }
    }
    let dir = log_dir(
        "plot-hostile/nan",
        &[
            "0,0,0,1,2,3,0,0,1,1,,,0,0,0",
            "1,0.001,0,1,2,3,0,0,1,1,,,0,inf,0",
        ],
    );
    let out = formation_tests::orchestrator_within(&["plot", s(&dir)], deadline);
    assert_eq!(out.code(), Some(1));
    let want = "trajectory.csv: line 3: column 14 (e2): `inf` is not a finite number";
    assert!(out.stderr.contains(want), "{}", out.stderr);
}

/// An SVG element as plotters writes it: its name, attributes, and (for `<text>`) its text.
struct Element<'a> {
    name: &'a str,
    tag: &'a str,
    text: &'a str,
}

impl Element<'_> {
    fn attr(&self, name: &str) -> Option<&str> {
        let key = format!(" {name}=\"");
        let at = self.tag.find(&key)? + key.len();
        Some(&self.tag[at..at + self.tag[at..].find('"')?])
    }
}

/// The elements of `svg`, in document order.
fn elements(svg: &str) -> Vec<Element<'_>> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').expect("a closed tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with(['/', '?', '!']) {
            continue;
        }
        let name = tag.split([' ', '/']).next().unwrap();
        let text = if name == "text" {
            rest[..rest.find("</text>").expect("a closed <text>")].trim()
        } else {
            ""
        };
        out.push(Element {
            name,
            tag: &tag[name.len()..],
            text,
        });
    }
    out
}

/// `#RRGGBB` with r = g = b: black, white and the greys (axes, grid, text, links, reference).
fn neutral(hex: &str) -> bool {
    hex.len() == 7 && hex[1..3] == hex[3..5] && hex[3..5] == hex[5..7]
}

/// Each robot's colour in one SVG figure, from its legend: plotters writes a legend's labels,
/// in order, then their markers (one polyline each) in the same order. Fails the test when a
/// robot has two colours in the figure, or when a series or dot is drawn in a colour that is
/// no robot's of the legend.
fn legend_colours(fig: &str, svg: &str) -> BTreeMap<u32, String> {
    let els = elements(svg);
    let mut pending: std::collections::VecDeque<&str> = Default::default();
    let mut colours = BTreeMap::new();
    for e in &els {
        match e.name {
            "text" if e.text.starts_with("robot ") || e.text.starts_with("reference") => {
                pending.push_back(e.text)
            }
            "polyline" if !pending.is_empty() => {
                let label = pending.pop_front().unwrap();
                let stroke = e.attr("stroke").expect("a stroke").to_string();
                let Some(id) = label.strip_prefix("robot ") else {
                    assert!(neutral(&stroke), "{fig}: `{label}` in {stroke}");
                    continue;
                };
                let id: u32 = id
                    .split(|c: char| !c.is_ascii_digit())
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap_or_else(|_| panic!("{fig}: `{label}`"));
                if let Some(before) = colours.insert(id, stroke.clone()) {
                    assert_eq!(before, stroke, "{fig}: robot {id} in two colours");
                }
            }
            _ => {}
        }
    }
    assert!(
        pending.is_empty(),
        "{fig}: labels without a marker: {pending:?}"
    );
    // Every coloured stroke and fill (the series, the trajectory's dots) is a robot's.
    let robots: Vec<&String> = colours.values().collect();
    for e in &els {
        for c in [e.attr("stroke"), e.attr("fill")].into_iter().flatten() {
            if c != "none" && !neutral(c) {
                assert!(
                    robots.contains(&&c.to_string()),
                    "{fig}: a {} in {c}, no robot's colour ({colours:?})",
                    e.name
                );
            }
        }
    }
    colours
}

/// The item "Figures and view" of the newcomer's issue: robot 1 was crimson in the error plots
/// and crimson was robot 0 in the trajectory, and the view had colours of its own. Now each id
/// has one colour (Okabe-Ito's, `orchestrator::palette`) in every figure of `simulate --plot`
/// and in the view, which gets the palette from the server. Nine robots: ids 7 and 8 take the
/// palette's first colours again.
#[test]
fn each_robot_has_one_colour_in_every_figure_and_in_the_view() {
    chromium();
    let run = Run::simulate("plot/colours")
        .robots(9)
        .formation("column")
        .duration(1.0)
        .flag("--plot")
        .run();
    let mut seen: BTreeMap<u32, (String, Vec<&str>)> = BTreeMap::new();
    for fig in FIGURES {
        let svg = read(&run.out.join(format!("plots/{fig}.svg")));
        let colours = legend_colours(fig, &svg);
        let want: Vec<u32> = match fig {
            "separation" | "bearing" => (1..9).collect(),
            "leader" => vec![0],
            _ => (0..9).collect(),
        };
        assert_eq!(colours.keys().copied().collect::<Vec<_>>(), want, "{fig}");
        for (id, c) in colours {
            let entry = seen.entry(id).or_insert_with(|| (c.clone(), Vec::new()));
            assert_eq!(
                entry.0, c,
                "robot {id}: {c} in {fig}, {} in {:?}",
                entry.0, entry.1
            );
            entry.1.push(fig);
        }
    }
    // The palette's colours, the ids beyond it cycling.
    let hex = |id: u32| seen[&id].0.as_str();
    assert_eq!(
        [hex(0), hex(1), hex(2), hex(3)],
        ["#0072B2", "#D55E00", "#009E73", "#CC79A7"]
    );
    assert_eq!((hex(7), hex(8)), (hex(0), hex(1)));
    for (id, (c, figs)) in &seen {
        assert_eq!(*c, robot_colour(*id).hex(), "robot {id}");
        assert!(figs.len() >= 4, "robot {id} in {figs:?}");
    }

    // The view: the palette it serves, and the colours its page draws the robots in.
    let dir = scratch_dir("plot/colours-view");
    let view = ViewServer::start(&[run.out.to_str().unwrap()], &dir);
    let meta: serde_json::Value =
        serde_json::from_str(&http_get(&view.url, "/api/meta").expect("/api/meta")).unwrap();
    let palette: Vec<&str> = meta["palette"]
        .as_array()
        .expect("a palette in /api/meta")
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(palette.len(), ROBOT_PALETTE.len());
    for (id, (c, _)) in &seen {
        assert_eq!(palette[*id as usize % palette.len()], c, "robot {id}");
    }
    let hold = Duration::from_millis(500);
    let page = dump_dom(
        &format!("{}?tick=last&paused=1&hold={}", view.url, hold.as_millis()),
        hold,
        &dir,
    );
    // The canvas's robots, as the page lists them (#robot-list: each body's fill).
    let mut drawn = BTreeMap::new();
    for (i, _) in page.dom.match_indices("<li class=\"robot\"") {
        let li = &elements(&page.dom[i..])[0];
        let id: u32 = li.attr("data-id").unwrap().parse().unwrap();
        drawn.insert(
            id,
            li.attr("data-fill").expect("a robot's fill").to_string(),
        );
    }
    let figures: BTreeMap<u32, String> = seen.iter().map(|(id, (c, _))| (*id, c.clone())).collect();
    assert_eq!(drawn, figures, "the view's robots against the figures'");
    // The trails and the error charts too.
    for (i, _) in page.dom.match_indices("<polyline ") {
        let e = &elements(&page.dom[i..])[0];
        if let (Some(id), Some(stroke)) = (e.attr("data-id"), e.attr("stroke")) {
            let id: u32 = id.parse().unwrap();
            assert_eq!(stroke, figures[&id], "a line of robot {id} in the view");
        }
    }
}

/// The steady-state ratio in a panel's title: `steady state, t ≥ 2 s: y range 1/R of the
/// whole run's`, one per panel, in document order.
fn steady_ratios(svg: &str) -> Vec<(String, f64)> {
    elements(svg)
        .into_iter()
        .filter(|e| e.name == "text" && e.text.starts_with("steady state, t ≥ "))
        .map(|e| {
            let r = e
                .text
                .split("y range 1/")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|r| r.parse::<f64>().ok())
                .unwrap_or_else(|| panic!("no ratio in `{}`", e.text));
            (e.text.to_string(), r)
        })
        .collect()
}

/// The newcomer's issue, "steady state after the transient": the initial transient set the y
/// scale of the error figures, and the steady state was a flat line. Each error figure has a
/// steady-state panel from 2 s on (or after the last large maneuver) with the y range of that
/// window only: for the paper's wedge
/// much narrower than the whole run's. Its y tick labels (plotters writes them right-aligned,
/// `text-anchor="end"`) span that narrower range.
#[test]
fn error_figures_have_a_steady_state_panel_with_its_own_y_range() {
    let run = Run::simulate("plot/steady").flag("--plot").run();
    for (fig, panels) in [("separation", 1), ("bearing", 1), ("leader", 3)] {
        let svg = read(&run.out.join(format!("plots/{fig}.svg")));
        let ratios = steady_ratios(&svg);
        assert_eq!(ratios.len(), panels, "{fig}: {ratios:?}");
        for (title, r) in &ratios {
            assert!(
                title.starts_with("steady state, t ≥ 2 s: "),
                "{fig}: {title}"
            );
            assert!(*r >= 1.0, "{fig}: {title}");
        }
        if fig != "leader" {
            assert!(ratios[0].1 >= 5.0, "{fig}: {ratios:?}");
            // The y labels of the whole run's panel, then of the steady state's.
            let els = elements(&svg);
            let split = els
                .iter()
                .position(|e| e.name == "text" && e.text.starts_with("steady state"))
                .unwrap();
            let span = |els: &[Element]| {
                let ys: Vec<f64> = els
                    .iter()
                    .filter(|e| e.name == "text" && e.attr("text-anchor") == Some("end"))
                    .filter_map(|e| e.text.parse::<f64>().ok())
                    .collect();
                assert!(ys.len() >= 3, "{fig}: y labels {ys:?}");
                ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - ys.iter().cloned().fold(f64::INFINITY, f64::min)
            };
            let (whole, steady) = (span(&els[..split]), span(&els[split..]));
            assert!(
                steady * 5.0 < whole,
                "{fig}: the steady state's labels span {steady}, the whole run's {whole}"
            );
        }
    }
    // A short run (1 s) still has the panel, from half the run on.
    let short = Run::simulate("plot/steady-short")
        .duration(1.0)
        .flag("--plot")
        .run();
    let svg = read(&short.out.join("plots/separation.svg"));
    let ratios = steady_ratios(&svg);
    assert_eq!(ratios.len(), 1, "{ratios:?}");
    let from: f64 = ratios[0].0["steady state, t ≥ ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((0.5..=0.9).contains(&from), "{ratios:?}");
    // The right-angle wedge turns at 3 s and 6 s, as hard as it starts: its steady state is
    // after the last turn, once the errors last exceed a tenth of their peak.
    let turns = Run::simulate("plot/steady-turns")
        .scenario("wedge-right-angle")
        .flag("--plot")
        .run();
    let svg = read(&turns.out.join("plots/separation.svg"));
    let ratios = steady_ratios(&svg);
    assert!(
        ratios[0].0.starts_with("steady state, t ≥ 8."),
        "{ratios:?}"
    );
    assert!(ratios[0].1 >= 3.0, "{ratios:?}");
}
