//! `orchestrator plot DIR`: the run's figures, as PNG and SVG, in `DIR/plots/`.
//!
//! `trajectory` (the formation in the plane, with the reference path and the formation drawn at
//! regular instants, equal axis scales), `separation` and `bearing` (the followers' errors over
//! time: the paper's figures 6 and 5), `leader` (the leaders' `e1, e2, e3`), `voltages`
//! (`u_r, u_l`) and `adaptation` (`|W1|, |W2|, rho_hat`).

pub mod axis;
pub mod data;

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context as _};
use plotters::coord::Shift;
use plotters::prelude::*;

use axis::Axis;
use data::{decimate, RobotSeries, RunData};

/// Most points drawn per series (min/max bucketing keeps the peaks).
const MAX_POINTS: usize = 2000;
/// Formation snapshots drawn on the trajectory figure.
const SNAPSHOTS: usize = 8;
const FONT: &str = "sans-serif";

/// The figures, in the order they are written.
pub const FIGURES: [&str; 6] = [
    "trajectory",
    "separation",
    "bearing",
    "leader",
    "voltages",
    "adaptation",
];

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Draws every figure of the run in `dir` into `dir/plots/`; returns the files written.
pub fn plot_dir(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    fonts();
    let data = RunData::read(dir)?;
    let out = dir.join("plots");
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written = Vec::new();
    for fig in FIGURES {
        let size = if fig == "trajectory" {
            (1000, 900)
        } else {
            (1100, 700)
        };
        let png = out.join(format!("{fig}.png"));
        let svg = out.join(format!("{fig}.svg"));
        {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            draw(&root, fig, &data).map_err(|e| anyhow!("{}: {e}", png.display()))?;
            root.present()
                .map_err(|e| anyhow!("{}: {e}", png.display()))?;
        }
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            draw(&root, fig, &data).map_err(|e| anyhow!("{}: {e}", svg.display()))?;
            root.present()
                .map_err(|e| anyhow!("{}: {e}", svg.display()))?;
        }
        written.extend([png, svg]);
    }
    Ok(written)
}

type DrawResult = Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &str, d: &RunData) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let followers: Vec<&RobotSeries> = d.robots.iter().filter(|r| r.follower).collect();
    let leaders: Vec<&RobotSeries> = d.robots.iter().filter(|r| !r.follower).collect();
    let title = |what: &str| format!("{}: {what}", d.name);
    match fig {
        "trajectory" => trajectory(root, d),
        "separation" => {
            let series = followers
                .iter()
                .map(|r| {
                    (
                        r.label(),
                        pick(r, |row| row.formation.map(|f| f.separation)),
                    )
                })
                .collect();
            time_chart(
                root,
                &title("separation error l_d - l_ij"),
                "separation error (m)",
                series,
                d.t_end,
            )
        }
        "bearing" => {
            let series = followers
                .iter()
                .map(|r| (r.label(), pick(r, |row| row.formation.map(|f| f.bearing))))
                .collect();
            time_chart(
                root,
                &title("bearing error psi_d - psi_ij"),
                "bearing error (rad)",
                series,
                d.t_end,
            )
        }
        "leader" => {
            let mut series = Vec::new();
            for r in &leaders {
                for (i, name) in ["e1 (m)", "e2 (m)", "e3 (rad)"].iter().enumerate() {
                    series.push((
                        format!("{}: {name}", r.label()),
                        pick(r, |row| row.e.map(|e| e[i])),
                    ));
                }
            }
            time_chart(
                root,
                &title("leader tracking errors e1, e2, e3"),
                "error (m, rad)",
                series,
                d.t_end,
            )
        }
        "voltages" => {
            let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
            let ur = d
                .robots
                .iter()
                .map(|r| (r.label(), pick(r, |row| Some(row.u[0]))))
                .collect();
            let ul = d
                .robots
                .iter()
                .map(|r| (r.label(), pick(r, |row| Some(row.u[1]))))
                .collect();
            time_chart(
                &top,
                &title("right motor voltage u_r"),
                "u_r (V)",
                ur,
                d.t_end,
            )?;
            time_chart(
                &bottom,
                &title("left motor voltage u_l"),
                "u_l (V)",
                ul,
                d.t_end,
            )
        }
        "adaptation" => {
            let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
            // A law without adaptation leaves these cells empty: no points.
            let nn = |r: &RobotSeries, f: fn(&lockstep::log::AdaptationRow) -> Option<f64>| {
                r.nn.iter()
                    .filter_map(|n| Some((n.t, f(n)?)))
                    .collect::<Vec<_>>()
            };
            let mut w = Vec::new();
            for r in &d.robots {
                w.push((format!("{}: |W1|", r.label()), nn(r, |n| n.w1_norm)));
                w.push((format!("{}: |W2|", r.label()), nn(r, |n| n.w2_norm)));
            }
            let rho = d
                .robots
                .iter()
                .map(|r| (r.label(), nn(r, |n| n.rho_hat)))
                .collect();
            time_chart(
                &top,
                &title("RBF weight norms |W1_hat|, |W2_hat|"),
                "norm",
                w,
                d.t_end,
            )?;
            time_chart(
                &bottom,
                &title("robust gain rho_hat"),
                "rho_hat",
                rho,
                d.t_end,
            )
        }
        other => Err(format!("unknown figure {other}")),
    }
}

fn pick(
    r: &RobotSeries,
    f: impl Fn(&lockstep::log::TrajectoryRow) -> Option<f64>,
) -> Vec<(f64, f64)> {
    r.rows
        .iter()
        .filter_map(|row| f(row).map(|y| (row.t, y)))
        .collect()
}

fn color(i: usize) -> RGBColor {
    let c = Palette99::pick(i).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

fn time_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    series: Vec<(String, Vec<(f64, f64)>)>,
    t_end: f64,
) -> DrawResult {
    let series: Vec<(String, Vec<(f64, f64)>)> = series
        .into_iter()
        .map(|(l, p)| (l, decimate(&p, MAX_POINTS)))
        .collect();
    let points = || series.iter().flat_map(|(_, p)| p.iter());
    let y = Axis::padded(points().map(|q| q.1), None);
    let t_min = points().map(|q| q.0).fold(0.0, f64::min);
    let x = Axis::time(t_min, t_end);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x.describe("t (s)"))
        .y_desc(y.describe(y_label))
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    for (i, (label, pts)) in series.into_iter().enumerate() {
        let c = color(i);
        let pts = pts.into_iter().map(|p| Axis::map(&x, &y, p));
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(1)))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)
}

/// The formation in the plane, equal axis scales.
fn trajectory<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, d: &RunData) -> DrawResult {
    let xs = d
        .robots
        .iter()
        .flat_map(|r| r.rows.iter().map(|row| row.state.x))
        .chain(d.reference.iter().map(|p| p.0));
    let ys = d
        .robots
        .iter()
        .flat_map(|r| r.rows.iter().map(|row| row.state.y))
        .chain(d.reference.iter().map(|p| p.1));
    // One unit for both axes: equal scales.
    let unit = Axis::unit_for(Axis::magnitude(xs.clone().chain(ys.clone())));
    let (xa, ya) = (Axis::padded(xs, Some(unit)), Axis::padded(ys, Some(unit)));
    let ((mut x0, mut x1), (mut y0, mut y1)) = ((xa.lo, xa.hi), (ya.lo, ya.hi));
    let at_unit = |p: (f64, f64)| Axis::map(&xa, &ya, p);
    // Equal scales: widen the narrower range to the plotting area's aspect.
    let (w, h) = root.dim_in_pixel();
    let aspect = (w as f64 - 100.0) / (h as f64 - 110.0);
    let (dx, dy) = (x1 - x0, y1 - y0);
    if dx / dy < aspect {
        let grow = (dy * aspect - dx) / 2.0;
        x0 -= grow;
        x1 += grow;
    } else {
        let grow = (dx / aspect - dy) / 2.0;
        y0 -= grow;
        y1 += grow;
    }
    let mut chart = ChartBuilder::on(root)
        .caption(format!("{}: formation trajectories", d.name), (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(xa.describe("x (m)"))
        .y_desc(ya.describe("y (m)"))
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    if !d.reference.is_empty() {
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(DashedLineSeries::new(
                decimate(&d.reference, MAX_POINTS).into_iter().map(at_unit),
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(err)?
            .label("reference q_r")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(2))
            });
    }
    for (i, r) in d.robots.iter().enumerate() {
        let c = color(i);
        let pts: Vec<(f64, f64)> = r
            .rows
            .iter()
            .map(|row| at_unit((row.state.x, row.state.y)))
            .collect();
        let step = pts.len().div_ceil(MAX_POINTS).max(1);
        let mut thin: Vec<(f64, f64)> = pts.iter().step_by(step).copied().collect();
        thin.extend(pts.last());
        chart
            .draw_series(LineSeries::new(thin, c.stroke_width(2)))
            .map_err(err)?
            .label(r.label())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    // The formation at regular instants: each follower joined to its leader.
    let row_at = |r: &RobotSeries, t: f64| {
        r.rows
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .filter(|row| (row.t - t).abs() < 1e-6 + 0.5 * d.t_end / SNAPSHOTS as f64)
            .copied()
    };
    let at = |r: &RobotSeries, t: f64| row_at(r, t).map(|row| at_unit((row.state.x, row.state.y)));
    for s in 0..=SNAPSHOTS {
        let t = d.t_end * s as f64 / SNAPSHOTS as f64;
        for r in &d.robots {
            let Some(row) = row_at(r, t) else {
                continue;
            };
            let me = at_unit((row.state.x, row.state.y));
            let Some(l) = r
                .leader_at(row.tick)
                .and_then(|l| d.robots.iter().find(|x| x.id == l))
            else {
                continue;
            };
            if let Some(lp) = at(l, t) {
                chart
                    .draw_series(LineSeries::new([lp, me], BLACK.mix(0.6).stroke_width(1)))
                    .map_err(err)?;
            }
        }
        for (i, r) in d.robots.iter().enumerate() {
            if let Some(p) = at(r, t) {
                chart
                    .draw_series(std::iter::once(Circle::new(p, 4, color(i).filled())))
                    .map_err(err)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)
}
