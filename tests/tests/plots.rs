//! `orchestrator plot` and `orchestrator report` as a user runs them.

use formation_tests::{orchestrator, read, scratch_dir};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

const FIGURES: [&str; 6] = ["trajectory", "separation", "bearing", "leader", "voltages", "adaptation"];

fn assert_figures(dir: &std::path::Path) {
    for fig in FIGURES {
        let png = std::fs::read(dir.join(format!("plots/{fig}.png"))).unwrap();
        assert!(png.len() > 10_000, "{fig}.png is {} bytes", png.len());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png signature");
        assert_eq!(&png[png.len() - 8..png.len() - 4], b"IEND", "{fig}.png ends with IEND");
        let svg = read(&dir.join(format!("plots/{fig}.svg")));
        assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "{fig}.svg is an SVG");
        assert!(svg.contains("robot 0") || svg.contains("robot 1"), "{fig}.svg names the robots");
    }
}

#[test]
fn plot_writes_every_figure_as_png_and_svg() {
    let dir = scratch_dir("plot");
    let run = dir.join("run");
    assert!(orchestrator(&["simulate", "--duration", "2", "--out", s(&run)]).status.success());
    let out = orchestrator(&["plot", s(&run)]);
    assert!(out.status.success());
    assert_figures(&run);
    // --plot on simulate does the same.
    let again = dir.join("again");
    assert!(orchestrator(&["simulate", "--duration", "1", "--out", s(&again), "--plot"]).status.success());
    assert_figures(&again);
}

#[test]
fn plot_refuses_a_missing_or_malformed_log_clearly() {
    let dir = scratch_dir("plot-bad");
    let out = orchestrator(&["plot", s(&dir.join("nothing"))]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nothing/trajectory.csv") && err.contains("cannot read"), "{err}");

    let bad = dir.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(
        bad.join("trajectory.csv"),
        "tick,t,robot,x,y,theta,v,omega,u_r,u_l,sep_err,bearing_err,e1,e2,e3\n0,0,0,1,2,3\n",
    )
    .unwrap();
    let out = orchestrator(&["plot", s(&bad)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad/trajectory.csv: line 2: 6 cells, expected 15"), "{err}");
}
