//! `orchestrator plot` and `orchestrator report` as a user runs them.

use formation_tests::{orchestrator, read, scratch_dir, Run, BUILTIN_SCENARIOS, FIGURES};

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
