//! The figures of a sweep, PNG and SVG in `DIR/figures/`, with `plot`'s fonts and palette:
//!
//! - `METRIC-vs-AXIS`: each metric (its first aggregate, e.g. `separation.rms.mean`) against
//!   each axis that is not a seed axis: the median over the runs at each value, with the 5-95 %
//!   band, one line per combination of the other non-seed axes (all pooled when there are more
//!   than [`MAX_LINES`]);
//! - `METRIC-AXIS1-x-AXIS2`: a heat map of the median over the first two non-seed axes.
//!
//! Percentiles interpolate linearly between order statistics (type 7, numpy's default).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context as _};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::experiment::{median, Experiment};
use super::results::{Results, Values};
use crate::plot::axis::Axis;
use crate::plot::{colour, draw_legend, err, fonts, mesh, FONT};

/// One value of an axis on a line: `(x, p5, median, p95)`.
type Band = (f64, f64, f64, f64);

/// Most lines on one figure before the other axes are pooled.
pub const MAX_LINES: usize = 7;

/// The `q` quantile (0..=1) of `sorted` (not empty), linear between order statistics.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// An axis's values on a chart: numbers as they are, anything else by position.
struct XValues {
    /// Per row.
    x: Vec<Option<f64>>,
    /// For a categorical axis: the label of each position.
    labels: Option<Vec<String>>,
}

fn x_values(v: &Values) -> XValues {
    match (v, v.as_f64()) {
        (Values::Bool(_), _) | (Values::Text(_), _) | (_, None) => {
            let cells: Vec<String> = match v {
                Values::Bool(b) => b
                    .iter()
                    .map(|x| x.map_or(String::new(), |x| x.to_string()))
                    .collect(),
                Values::Text(t) => t.iter().map(|x| x.clone().unwrap_or_default()).collect(),
                _ => unreachable!("numbers are handled below"),
            };
            let mut labels: Vec<String> = Vec::new();
            for c in &cells {
                if !labels.contains(c) {
                    labels.push(c.clone());
                }
            }
            XValues {
                x: cells
                    .iter()
                    .map(|c| labels.iter().position(|l| l == c).map(|p| p as f64))
                    .collect(),
                labels: Some(labels),
            }
        }
        (_, Some(x)) => XValues { x, labels: None },
    }
}

fn file_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The cell text of row `i` of `v`, for legends.
fn cell(v: &Values, i: usize) -> String {
    match v {
        Values::Int(x) => x[i].map_or("-".into(), |x| x.to_string()),
        Values::Float(x) => x[i].map_or("-".into(), |x| format!("{x}")),
        Values::Text(x) => x[i].clone().unwrap_or_default(),
        Values::Bool(x) => x[i].map_or("-".into(), |x| x.to_string()),
    }
}

/// Draws every figure; returns the files written.
pub fn draw(e: &Experiment, table: &Results, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    fonts();
    let axes: Vec<usize> = (0..e.axes.len()).filter(|&a| !e.axes[a].seeds).collect();
    let Some(agg) = e.aggregates.first() else {
        return Ok(Vec::new());
    };
    if axes.is_empty() {
        return Ok(Vec::new());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();
    for m in &e.metrics {
        let name = format!("{}.{}", m.name, agg.name());
        let Some(Values::Float(y)) = table.column(&name).map(|c| &c.values) else {
            continue;
        };
        if y.iter().all(Option::is_none) {
            continue;
        }
        for &a in &axes {
            let others: Vec<usize> = axes.iter().copied().filter(|&o| o != a).collect();
            let fig = Figure::Lines { axis: a, others };
            written.extend(render(e, table, y, &name, &fig, dir)?);
        }
        if axes.len() >= 2 {
            let fig = Figure::Heat {
                x: axes[0],
                y: axes[1],
            };
            written.extend(render(e, table, y, &name, &fig, dir)?);
        }
    }
    Ok(written)
}

enum Figure {
    Lines { axis: usize, others: Vec<usize> },
    Heat { x: usize, y: usize },
}

fn render(
    e: &Experiment,
    table: &Results,
    metric: &[Option<f64>],
    name: &str,
    fig: &Figure,
    dir: &Path,
) -> anyhow::Result<Vec<PathBuf>> {
    let stem = match fig {
        Figure::Lines { axis, .. } => {
            format!("{}-vs-{}", file_name(name), file_name(&e.axes[*axis].path))
        }
        Figure::Heat { x, y } => format!(
            "{}-{}-x-{}",
            file_name(name),
            file_name(&e.axes[*x].path),
            file_name(&e.axes[*y].path)
        ),
    };
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let size = (1100, 750);
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw_on(&root, e, table, metric, name, fig)
            .map_err(|m| anyhow!("{}: {m}", png.display()))?;
        root.present()
            .map_err(|m| anyhow!("{}: {m}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw_on(&root, e, table, metric, name, fig)
            .map_err(|m| anyhow!("{}: {m}", svg.display()))?;
        root.present()
            .map_err(|m| anyhow!("{}: {m}", svg.display()))?;
    }
    Ok(vec![png, svg])
}

fn column<'a>(table: &'a Results, e: &Experiment, a: usize) -> &'a Values {
    &table
        .column(&e.axes[a].path)
        .expect("every axis has a column")
        .values
}

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    e: &Experiment,
    table: &Results,
    metric: &[Option<f64>],
    name: &str,
    fig: &Figure,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let seeds: Vec<&str> = e
        .axes
        .iter()
        .filter(|a| a.seeds)
        .map(|a| a.path.as_str())
        .collect();
    let over = if seeds.is_empty() {
        String::new()
    } else {
        format!(" over {}", seeds.join(", "))
    };
    match fig {
        Figure::Lines { axis, others } => {
            let xv = x_values(column(table, e, *axis));
            // Lines: one per combination of the other axes, unless there are too many.
            let key = |i: usize| -> String {
                others
                    .iter()
                    .map(|&o| format!("{} = {}", e.axes[o].path, cell(column(table, e, o), i)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let mut lines: BTreeMap<String, BTreeMap<u64, (f64, Vec<f64>)>> = BTreeMap::new();
            let mut order: Vec<String> = Vec::new();
            for (i, (&x, &y)) in xv.x.iter().zip(metric).enumerate() {
                let (Some(x), Some(y)) = (x, y) else {
                    continue;
                };
                let k = key(i);
                if !order.contains(&k) {
                    order.push(k.clone());
                }
                lines
                    .entry(k)
                    .or_default()
                    .entry(x.to_bits())
                    .or_insert((x, Vec::new()))
                    .1
                    .push(y);
            }
            let pooled = order.len() > MAX_LINES;
            if pooled {
                let mut all: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
                for (_, pts) in std::mem::take(&mut lines) {
                    for (k, (x, ys)) in pts {
                        all.entry(k).or_insert((x, Vec::new())).1.extend(ys);
                    }
                }
                order = vec![format!(
                    "all other axes pooled ({} combinations)",
                    order.len()
                )];
                lines.insert(order[0].clone(), all);
            }
            // (x, p5, median, p95) per line, in x order.
            let stats: Vec<(String, Vec<Band>)> = order
                .iter()
                .map(|k| {
                    let mut pts: Vec<Band> = lines[k]
                        .values()
                        .map(|(x, ys)| {
                            let mut s = ys.clone();
                            s.sort_by(f64::total_cmp);
                            (*x, quantile(&s, 0.05), median(&s), quantile(&s, 0.95))
                        })
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    (k.clone(), pts)
                })
                .collect();
            let xs = stats.iter().flat_map(|s| s.1.iter().map(|p| p.0));
            let ys = stats
                .iter()
                .flat_map(|s| s.1.iter().flat_map(|p| [p.1, p.3]));
            let x = Axis::padded(xs.clone(), Some(1.0));
            let y = Axis::padded(ys, None);
            let mut chart = ChartBuilder::on(root)
                .caption(
                    format!(
                        "{}: {name} vs {} (median, 5-95 %{over})",
                        e.name, e.axes[*axis].path
                    ),
                    (FONT, 17),
                )
                .margin(14)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)
                .map_err(err)?;
            match &xv.labels {
                Some(labels) => {
                    let labels = labels.clone();
                    chart
                        .configure_mesh()
                        .x_labels(labels.len() + 2)
                        .x_label_formatter(&move |v: &f64| {
                            let i = v.round();
                            if (v - i).abs() < 1e-6 && i >= 0.0 {
                                labels.get(i as usize).cloned().unwrap_or_default()
                            } else {
                                String::new()
                            }
                        })
                        .x_desc(e.axes[*axis].path.clone())
                        .y_desc(y.describe(name))
                        .label_style((FONT, 14))
                        .draw()
                        .map_err(err)?;
                }
                None => mesh(
                    &mut chart,
                    (x.lo..x.hi, e.axes[*axis].path.clone()),
                    (y.lo..y.hi, y.describe(name)),
                )?,
            }
            for (n, (label, pts)) in stats.iter().enumerate() {
                let c = colour(n as u32);
                let map = |p: (f64, f64)| Axis::map(&x, &y, p);
                if pts.len() > 1 {
                    let band: Vec<(f64, f64)> = pts
                        .iter()
                        .map(|p| map((p.0, p.3)))
                        .chain(pts.iter().rev().map(|p| map((p.0, p.1))))
                        .collect();
                    chart
                        .draw_series(std::iter::once(Polygon::new(band, c.mix(0.18).filled())))
                        .map_err(err)?;
                }
                for p in pts {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![map((p.0, p.1)), map((p.0, p.3))],
                            c.mix(0.5).stroke_width(1),
                        )))
                        .map_err(err)?;
                }
                let line: Vec<(f64, f64)> = pts.iter().map(|p| map((p.0, p.2))).collect();
                chart
                    .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                    .map_err(err)?
                    .label(if label.is_empty() {
                        "median".to_string()
                    } else {
                        label.clone()
                    })
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                    });
                chart
                    .draw_series(line.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                    .map_err(err)?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)
        }
        Figure::Heat { x: ax, y: ay } => {
            let labels = |a: usize| -> Vec<String> {
                let v = column(table, e, a);
                let mut out: Vec<String> = Vec::new();
                let mut keyed: Vec<(Option<f64>, String)> = (0..table.rows)
                    .map(|i| (v.as_f64().and_then(|f| f[i]), cell(v, i)))
                    .collect();
                keyed.sort_by(|p, q| match (p.0, q.0) {
                    (Some(a), Some(b)) => a.total_cmp(&b),
                    _ => std::cmp::Ordering::Equal,
                });
                for (_, c) in keyed {
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
                out
            };
            let (lx, ly) = (labels(*ax), labels(*ay));
            let (cx, cy) = (column(table, e, *ax), column(table, e, *ay));
            let mut cells: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); ly.len()]; lx.len()];
            for (i, &m) in metric.iter().enumerate() {
                let Some(m) = m else { continue };
                let px = lx.iter().position(|l| *l == cell(cx, i)).expect("listed");
                let py = ly.iter().position(|l| *l == cell(cy, i)).expect("listed");
                cells[px][py].push(m);
            }
            let medians: Vec<Vec<Option<f64>>> = cells
                .iter()
                .map(|col| {
                    col.iter()
                        .map(|v| (!v.is_empty()).then(|| median(v)))
                        .collect()
                })
                .collect();
            let all: Vec<f64> = medians.iter().flatten().flatten().copied().collect();
            let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (plot, bar) = root.split_horizontally(root.dim_in_pixel().0 - 140);
            let mut chart = ChartBuilder::on(&plot)
                .caption(format!("{}: median {name}{over}", e.name), (FONT, 20))
                .margin(14)
                .x_label_area_size(45)
                .y_label_area_size(90)
                .build_cartesian_2d(-0.5..lx.len() as f64 - 0.5, -0.5..ly.len() as f64 - 0.5)
                .map_err(err)?;
            let (fx, fy) = (lx.clone(), ly.clone());
            let pick = |labels: Vec<String>| {
                move |v: &f64| {
                    let i = v.round();
                    if (v - i).abs() < 1e-6 && i >= 0.0 {
                        labels.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                }
            };
            let (px, py) = (pick(fx), pick(fy));
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(lx.len().min(30) * 2 + 1)
                .y_labels(ly.len().min(30) * 2 + 1)
                .x_label_formatter(&px)
                .y_label_formatter(&py)
                .x_desc(e.axes[*ax].path.clone())
                .y_desc(e.axes[*ay].path.clone())
                .label_style((FONT, 14))
                .draw()
                .map_err(err)?;
            let shade = |v: f64| {
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                viridis(t)
            };
            for (i, col) in medians.iter().enumerate() {
                for (j, m) in col.iter().enumerate() {
                    let Some(m) = m else { continue };
                    let (x, y) = (i as f64, j as f64);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                            shade(*m).filled(),
                        )))
                        .map_err(err)?;
                    if lx.len() <= 12 && ly.len() <= 12 {
                        let t = if hi > lo { (m - lo) / (hi - lo) } else { 0.5 };
                        let ink = if t > 0.6 { BLACK } else { WHITE };
                        chart
                            .draw_series(std::iter::once(Text::new(
                                short(*m),
                                (x - 0.3, y + 0.05),
                                (FONT, 13).into_font().color(&ink),
                            )))
                            .map_err(err)?;
                    }
                }
            }
            // The colour bar.
            let mut key = ChartBuilder::on(&bar)
                .margin_top(60)
                .margin_bottom(60)
                .margin_right(10)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..1.0, lo..if hi > lo { hi } else { lo + 1.0 })
                .map_err(err)?;
            key.configure_mesh()
                .disable_x_mesh()
                .disable_x_axis()
                .y_labels(8)
                .label_style((FONT, 12))
                .draw()
                .map_err(err)?;
            let steps = 100;
            let span = if hi > lo { hi - lo } else { 1.0 };
            key.draw_series((0..steps).map(|s| {
                let v0 = lo + span * s as f64 / steps as f64;
                let v1 = lo + span * (s + 1) as f64 / steps as f64;
                Rectangle::new([(0.0, v0), (1.0, v1)], shade(v0).filled())
            }))
            .map_err(err)?;
            Ok(())
        }
    }
}

/// Four significant digits, in plain notation where that is short.
fn short(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Matplotlib's viridis at `t` in [0, 1], between nine of its colours.
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 45, 123),
        (59, 82, 139),
        (44, 114, 142),
        (33, 145, 140),
        (40, 174, 128),
        (94, 201, 98),
        (173, 220, 48),
        (253, 231, 37),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn quantiles_interpolate_between_order_statistics_as_numpy() {
        let s = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&s, 0.0), 1.0);
        assert_eq!(quantile(&s, 0.5), 3.0);
        assert_eq!(quantile(&s, 1.0), 5.0);
        // numpy.percentile([1, 2, 3, 4, 5], 5) == 1.2, (.., 95) == 4.8
        assert!((quantile(&s, 0.05) - 1.2).abs() < 1e-12);
        assert!((quantile(&s, 0.95) - 4.8).abs() < 1e-12);
        assert_eq!(quantile(&[7.0], 0.95), 7.0);
    }
}
