//! `orchestrator plot DIR`: the run's figures, as PNG and SVG, in `DIR/plots/`.
//!
//! `trajectory` (the formation in the plane, with the reference path and the formation drawn at
//! regular instants, equal axis scales), `separation` and `bearing` (the followers' errors over
//! time: the paper's figures 6 and 5), `leader` (the leaders' `e1, e2, e3`), `voltages`
//! (`u_r, u_l`) and `adaptation` (`|W1|, |W2|, rho_hat`). Each error (separation, bearing,
//! `e1, e2, e3`) is drawn twice: over the whole run, and in a steady-state panel from
//! [`SETTLE_S`] after each robot's first row on, with the y range of that window only (the
//! initial transient otherwise sets the scale and the steady state is a flat line).

pub mod axis;
pub mod data;

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context as _};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use axis::Axis;
use data::{decimate, RobotSeries, RunData};

use crate::palette::robot_colour;

/// Most points drawn per series (min/max bucketing keeps the peaks).
const MAX_POINTS: usize = 2000;
/// Formation snapshots drawn on the trajectory figure.
const SNAPSHOTS: usize = 8;
pub(crate) const FONT: &str = "sans-serif";
/// Most tick labels per axis.
const LABELS: usize = 11;
/// Where the steady-state panels start, s after a robot's first row (the paper's runs settle
/// within 2 s); half the run for runs shorter than twice this.
pub const SETTLE_S: f64 = 2.0;
/// The steady-state panel's least y range, as a share of the whole run's: a steady state of
/// (nearly) exact zeros is drawn flat, not blown up to its rounding noise.
const LEAST_ZOOM: f64 = 1e-3;
/// The steady state starts no earlier than the last time an error exceeds this share of its
/// peak over the run (when that leaves a tenth of the run to show).
const SETTLED: f64 = 0.1;
/// The title of a steady-state panel starts with this.
pub const STEADY_TITLE: &str = "steady state";

/// The figures, in the order they are written.
pub const FIGURES: [&str; 6] = [
    "trajectory",
    "separation",
    "bearing",
    "leader",
    "voltages",
    "adaptation",
];

pub(crate) fn fonts() {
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
        let size = match fig {
            "trajectory" => (1000, 900),
            "leader" => (1500, 1050),
            "adaptation" | "separation" | "bearing" => (1100, 1000),
            _ => (1100, 700),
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

pub(crate) type DrawResult = Result<(), String>;

pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A chart's legend in `plot`'s look: white, framed, at `position`.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
) -> DrawResult {
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(err)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &str, d: &RunData) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let followers: Vec<&RobotSeries> = d.robots.iter().filter(|r| r.follower).collect();
    let leaders: Vec<&RobotSeries> = d.robots.iter().filter(|r| !r.follower).collect();
    let title = |what: &str| format!("{}: {what}", d.name);
    // One series per robot, in the robot's colour.
    let per_robot = |robots: &[&RobotSeries], f: &dyn Fn(&RobotSeries) -> Vec<(f64, f64)>| {
        robots
            .iter()
            .map(|r| Series {
                id: r.id,
                label: r.label(),
                points: f(r),
            })
            .collect::<Vec<_>>()
    };
    let all: Vec<&RobotSeries> = d.robots.iter().collect();
    match fig {
        "trajectory" => trajectory(root, d),
        "separation" => error_chart(
            root,
            &title("separation error l_d − l_ij"),
            "l_d − l_ij (m)",
            per_robot(&followers, &|r| {
                pick(r, |row| row.formation.map(|f| f.separation))
            }),
            d.t_end,
            Beside::Below,
        ),
        "bearing" => error_chart(
            root,
            &title("bearing error ψ_d − ψ_ij"),
            "ψ_d − ψ_ij (rad)",
            per_robot(&followers, &|r| {
                pick(r, |row| row.formation.map(|f| f.bearing))
            }),
            d.t_end,
            Beside::Below,
        ),
        "leader" => {
            // One panel per error: each robot keeps its one colour.
            let panels = split_rows(root, 3);
            let what = [
                ("error e₁ (forward, in the robot's frame)", "e₁ (m)"),
                ("error e₂ (lateral, in the robot's frame)", "e₂ (m)"),
                ("error e₃ (heading)", "e₃ (rad)"),
            ];
            for (i, (area, (name, y))) in panels.iter().zip(what).enumerate() {
                error_chart(
                    area,
                    &title(&format!("leader tracking {name}")),
                    y,
                    per_robot(&leaders, &|r| pick(r, |row| row.e.map(|e| e[i]))),
                    d.t_end,
                    Beside::Right,
                )?;
            }
            Ok(())
        }
        "voltages" => {
            let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
            time_chart(
                &top,
                &title("right motor voltage u_r"),
                "u_r (V)",
                per_robot(&all, &|r| pick(r, |row| Some(row.u[0]))),
                d.t_end,
            )?;
            time_chart(
                &bottom,
                &title("left motor voltage u_l"),
                "u_l (V)",
                per_robot(&all, &|r| pick(r, |row| Some(row.u[1]))),
                d.t_end,
            )
        }
        "adaptation" => {
            // A law without adaptation leaves these cells empty: no points.
            let nn = |r: &RobotSeries, f: AdaptationCell| {
                r.nn.iter()
                    .filter_map(|n| Some((n.t, f(n)?)))
                    .collect::<Vec<_>>()
            };
            let panels = split_rows(root, 3);
            let what: [(&str, &str, AdaptationCell); 3] = [
                ("RBF weight norm |Ŵ₁|", "|Ŵ₁|", |n| n.w1_norm),
                ("RBF weight norm |Ŵ₂|", "|Ŵ₂|", |n| n.w2_norm),
                ("robust gain ρ_hat", "ρ_hat", |n| n.rho_hat),
            ];
            for (area, (name, y, f)) in panels.iter().zip(what) {
                time_chart(
                    area,
                    &title(name),
                    y,
                    per_robot(&all, &|r| nn(r, f)),
                    d.t_end,
                )?;
            }
            Ok(())
        }
        other => Err(format!("unknown figure {other}")),
    }
}

/// `area` cut into `n` rows of equal height.
fn split_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    n: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    area.split_evenly((n, 1))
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

/// One cell of `adaptation.csv`, if the row has it.
type AdaptationCell = fn(&lockstep::log::AdaptationRow) -> Option<f64>;

/// One robot's line on a time chart.
struct Series {
    id: u32,
    label: String,
    points: Vec<(f64, f64)>,
}

/// Robot `id`'s colour ([`crate::palette`]: the same in every figure and in the view).
pub(crate) fn colour(id: u32) -> RGBColor {
    let c = robot_colour(id);
    RGBColor(c.0, c.1, c.2)
}

/// The mesh of a chart: labels at plotters' own key points, written by [`axis::tick_format`]
/// (no `-0.0`, no `.0` on integers).
pub(crate) fn mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    (x, x_desc): (std::ops::Range<f64>, String),
    (y, y_desc): (std::ops::Range<f64>, String),
) -> DrawResult {
    let fx = axis::tick_format(x.start, x.end, LABELS);
    let fy = axis::tick_format(y.start, y.end, LABELS);
    chart
        .configure_mesh()
        .x_labels(LABELS)
        .y_labels(LABELS)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .draw()
        .map_err(err)
}

fn time_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    series: Vec<Series>,
    t_end: f64,
) -> DrawResult {
    let series = decimated(series);
    let points = || series.iter().flat_map(|s| s.points.iter());
    let y = Axis::padded(points().map(|q| q.1), None);
    let t_min = points().map(|q| q.0).fold(0.0, f64::min);
    let x = Axis::time(t_min, t_end);
    chart_on(area, title, y_label, series, x, y, true)
}

fn decimated(series: Vec<Series>) -> Vec<Series> {
    series
        .into_iter()
        .map(|s| Series {
            points: decimate(&s.points, MAX_POINTS),
            ..s
        })
        .collect()
}

/// Where an error chart's steady-state panel goes.
#[derive(Clone, Copy)]
enum Beside {
    /// Below the whole run (a figure of its own).
    Below,
    /// Right of it (one row of a figure of several).
    Right,
}

/// One error over the whole run, and beside it ([`Beside`]) the steady state: from
/// [`SETTLE_S`] after each robot's first row (half the run in a short one), or later, once the
/// errors last exceed [`SETTLED`] of their peak, to the end, with the y range of that window only (10 % padding, at least [`LEAST_ZOOM`] of the whole run's range).
fn error_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    series: Vec<Series>,
    t_end: f64,
    beside: Beside,
) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (whole, steady) = match beside {
        Beside::Below => area.split_vertically(h * 11 / 20),
        Beside::Right => area.split_horizontally(w * 3 / 5),
    };
    let series = decimated(series);
    let settle = if t_end >= 2.0 * SETTLE_S {
        SETTLE_S
    } else {
        t_end / 2.0
    };
    // Each robot's steady state: from `settle` after its own first row (a joiner's transient
    // is its own).
    let late: Vec<Series> = series
        .iter()
        .map(|s| {
            let from = s.points.first().map_or(0.0, |p| p.0) + settle;
            Series {
                id: s.id,
                label: s.label.clone(),
                points: s.points.iter().copied().filter(|p| p.0 >= from).collect(),
            }
        })
        .collect();
    // Later maneuvers as large as the start (the right-angle turns): the steady state begins
    // once the errors last exceed SETTLED of their peak, if that leaves a tenth of the run.
    let peak = Axis::magnitude(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let last_big = late
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.1.abs() > SETTLED * peak)
        .map(|p| p.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let start = match (last_big * 10.0).ceil() / 10.0 {
        t if t > settle && t <= t_end - 0.1 * t_end.abs() => t,
        _ => settle,
    };
    let late: Vec<Series> = late
        .into_iter()
        .map(|s| Series {
            points: s.points.into_iter().filter(|p| p.0 >= start).collect(),
            ..s
        })
        .collect();
    let points = |ss: &[Series]| {
        ss.iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .collect::<Vec<_>>()
    };
    let all = points(&series);
    let y = Axis::padded(all.iter().copied(), None);
    let t_min = series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .fold(0.0, f64::min);
    let x = Axis::time(t_min, t_end);
    let zoom_y = Axis::zoomed(points(&late).into_iter(), LEAST_ZOOM * y.width());
    let ratio = y.width() / zoom_y.width();
    let zoom_x = Axis {
        lo: (start / x.unit).min(x.hi - 1e-3 * x.hi.abs().max(1.0)),
        ..x
    };
    chart_on(&whole, title, y_label, series, x, y, true)?;
    let zoom_title = format!(
        "{STEADY_TITLE}, t ≥ {start} s: y range 1/{} of the whole run's",
        // f64's Display: `2`, `0.5`, `37` (no `.0`).
        if ratio >= 10.0 {
            ratio.round()
        } else {
            (ratio * 10.0).round() / 10.0
        }
    );
    chart_on(&steady, &zoom_title, y_label, late, zoom_x, zoom_y, false)
}

/// A time chart of `series` over the ranges `x` and `y`, with a legend of the robots when
/// `legend`.
fn chart_on<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    series: Vec<Series>,
    x: Axis,
    y: Axis,
    legend: bool,
) -> DrawResult {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)
        .map_err(err)?;
    mesh(
        &mut chart,
        (x.lo..x.hi, x.describe("t (s)")),
        (y.lo..y.hi, y.describe(y_label)),
    )?;
    for s in series {
        let c = colour(s.id);
        // Inside the ranges only: the steady-state panel's window cuts the transient off.
        let pts = s
            .points
            .into_iter()
            .map(|p| Axis::map(&x, &y, p))
            .filter(|p| p.0 >= x.lo && p.0 <= x.hi);
        let mut pieces = jumps_apart(pts, 0.2 * (y.hi - y.lo)).into_iter();
        let first = pieces.next().unwrap_or_default();
        let drawn = chart
            .draw_series(LineSeries::new(first, c.stroke_width(2)))
            .map_err(err)?;
        if legend {
            drawn.label(s.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
            });
        }
        for piece in pieces.filter(|p| p.len() > 1) {
            chart
                .draw_series(LineSeries::new(piece, c.stroke_width(2)))
                .map_err(err)?;
        }
    }
    if !legend {
        return Ok(());
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// The polyline `pts` cut at every jump of more than `jump` in y, each jump a piece of its own:
/// the bitmap backend joins the segments of a thick line with miters, and the near reversal at
/// the top or bottom of a jump (a heading error wrapping by π/2) drew a miter spike far beyond the
/// chart.
fn jumps_apart(pts: impl Iterator<Item = (f64, f64)>, jump: f64) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in pts {
        let last = pieces.last_mut().expect("a piece");
        match last.last().copied() {
            Some(q) if (p.1 - q.1).abs() > jump => {
                pieces.push(vec![q, p]);
                pieces.push(vec![p]);
            }
            _ => last.push(p),
        }
    }
    pieces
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
    mesh(
        &mut chart,
        (x0..x1, xa.describe("x (m)")),
        (y0..y1, ya.describe("y (m)")),
    )?;
    for r in &d.robots {
        let c = colour(r.id);
        let pts: Vec<(f64, f64)> = r
            .rows
            .iter()
            .map(|row| at_unit((row.state.x, row.state.y)))
            .collect();
        chart
            .draw_series(LineSeries::new(thin(&pts, MAX_POINTS), c.stroke_width(2)))
            .map_err(err)?
            .label(r.label())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    // The reference on top of the leaders' paths (which follow it closely): dark dashes, with
    // the leader's colour between them.
    if !d.reference.is_empty() {
        let ink = RGBColor(40, 40, 40);
        // Every n-th point: a path in the plane, not a time series ([`decimate`]'s min/max
        // buckets would zigzag across it).
        let path: Vec<(f64, f64)> = thin(&d.reference, MAX_POINTS)
            .into_iter()
            .map(at_unit)
            .collect();
        // Dashes by arc length (equal scales: the same length in x and y), about 9 px on 6.
        let px = (x1 - x0) / f64::from(w.max(1));
        chart
            .draw_series(
                dashes(&path, 9.0 * px, 6.0 * px)
                    .into_iter()
                    .map(|dash| PathElement::new(dash, ink.stroke_width(2))),
            )
            .map_err(err)?
            .label("reference q_r (dashed)")
            .legend(move |p| {
                EmptyElement::at(p)
                    + PathElement::new(vec![(0, 0), (7, 0)], ink.stroke_width(2))
                    + PathElement::new(vec![(11, 0), (18, 0)], ink.stroke_width(2))
            });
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
        for r in &d.robots {
            if let Some(p) = at(r, t) {
                chart
                    .draw_series(std::iter::once(Circle::new(p, 4, colour(r.id).filled())))
                    .map_err(err)?;
            }
        }
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)
}

/// At most about `max` points of the path `pts`: every n-th, and the last.
fn thin(pts: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    let step = pts.len().div_ceil(max.max(1)).max(1);
    let mut out: Vec<(f64, f64)> = pts.iter().step_by(step).copied().collect();
    if pts.len() > 1 && !(pts.len() - 1).is_multiple_of(step) {
        out.extend(pts.last());
    }
    out
}

/// The polyline `path` cut into dashes of length `on` with gaps of `off` (along its arc length).
fn dashes(path: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    if !(on > 0.0 && off > 0.0) || path.len() < 2 {
        return out;
    }
    let mut dash: Vec<(f64, f64)> = vec![path[0]];
    // Where along the current dash (drawing) or gap (not drawing) the pen is.
    let (mut drawing, mut left) = (true, on);
    for seg in path.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let p = (a.0 + (b.0 - a.0) * at / len, a.1 + (b.1 - a.1) * at / len);
            // The end of a dash, or the start of the next.
            dash.push(p);
            if drawing {
                out.push(std::mem::take(&mut dash));
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - at;
        if drawing {
            dash.push(b);
        }
    }
    if drawing && dash.len() > 1 {
        out.push(dash);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_is_cut_into_dashes_along_its_length() {
        let d = dashes(&[(0.0, 0.0), (10.0, 0.0), (30.0, 0.0)], 9.0, 6.0);
        assert_eq!(
            d,
            [vec![(0.0, 0.0), (9.0, 0.0)], vec![(15.0, 0.0), (24.0, 0.0)]]
        );
        let pieces = jumps_apart(
            [(0.0, 0.0), (1.0, 0.0), (2.0, 5.0), (3.0, 5.0)].into_iter(),
            1.0,
        );
        assert_eq!(
            pieces,
            [
                vec![(0.0, 0.0), (1.0, 0.0)],
                vec![(1.0, 0.0), (2.0, 5.0)],
                vec![(2.0, 5.0), (3.0, 5.0)]
            ]
        );
        let t = thin(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)], 2);
        assert_eq!(t, [(0.0, 0.0), (2.0, 0.0), (3.0, 0.0)]);
        assert!(thin(&[], 10).is_empty());
    }
}
