//! `orchestrator report`: the paper's experiments, their figures and a metrics table in
//! `DIR/report.md`: both references, each with the full controller, without the NN and robust
//! term, and without the load change.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use lockstep::log::TrajectoryRow;
use scenario::Scenario;

use crate::command::simulate;
use crate::run_config::RunConfig;
use crate::setup::ScenarioFlags;

/// Flags of `report`.
#[derive(Clone, Debug, clap::Args)]
pub struct ReportArgs {
    /// Output directory: report.md, and one run directory (logs and plots) per experiment.
    #[arg(long, value_name = "DIR", default_value = "docs/report")]
    pub out: PathBuf,
    /// Shorten every run to at most this many seconds (a positive number; for a quick look).
    #[arg(long, value_name = "S", value_parser = parse_positive)]
    pub duration: Option<f64>,
}

/// A positive, finite number (`--duration`): NaN would shorten nothing, silently.
fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("`{s}` is not a positive number of seconds")),
    }
}

/// Error band for the settling time: 2 cm of separation, 2 degrees of bearing.
const BAND_SEPARATION: f64 = 0.02;
const BAND_BEARING_DEG: f64 = 2.0;
/// Window after an event in which its peak error is taken, in s.
const WINDOW: f64 = 2.0;
/// A difference counts as measurable from this relative size and
const MEASURABLE: f64 = 0.01;
/// this absolute size, in m (for the effort: this fraction of its value).
const MEASURABLE_M: f64 = 1e-4;

/// The variants of each reference.
const VARIANTS: [(&str, &str); 3] = [
    ("full", "full controller"),
    ("no-nn", "no NN, no robust term"),
    ("no-load-change", "no load change"),
];

/// One follower's metrics in one experiment.
#[derive(Debug, Clone)]
struct Metrics {
    robot: u32,
    rms_sep: f64,
    max_sep: f64,
    rms_bearing: f64,
    max_bearing: f64,
    /// Time after which the follower stays in the band until the first event; `None` if it is
    /// still outside then.
    settling: Option<f64>,
    peak_load_sep: f64,
    peak_load_bearing: f64,
    peak_ref_sep: f64,
    peak_ref_bearing: f64,
    effort: f64,
}

fn metrics(rows: &[TrajectoryRow], robot: u32, h: f64, load_at: f64, changes: &[f64]) -> Metrics {
    let mine: Vec<&TrajectoryRow> = rows.iter().filter(|r| r.robot == robot).collect();
    let first_event = changes
        .iter()
        .copied()
        .chain([load_at])
        .fold(f64::INFINITY, f64::min);
    let (mut s2, mut b2, mut ms, mut mb, mut effort) = (0.0, 0.0, 0.0f64, 0.0f64, 0.0);
    let mut last_out: Option<f64> = None;
    let (mut pls, mut plb, mut prs, mut prb) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let in_window = |t: f64, at: f64| t >= at && t < at + WINDOW;
    for r in &mine {
        let f = r.formation.expect("a follower's row");
        let (s, b) = (f.separation.abs(), f.bearing.abs());
        s2 += s * s;
        b2 += b * b;
        ms = ms.max(s);
        mb = mb.max(b);
        effort += (r.u[0] * r.u[0] + r.u[1] * r.u[1]) * h;
        if r.t < first_event && (s >= BAND_SEPARATION || b >= BAND_BEARING_DEG.to_radians()) {
            last_out = Some(r.t);
        }
        if in_window(r.t, load_at) {
            pls = pls.max(s);
            plb = plb.max(b);
        }
        if changes.iter().any(|c| in_window(r.t, *c)) {
            prs = prs.max(s);
            prb = prb.max(b);
        }
    }
    let n = mine.len().max(1) as f64;
    let settled = match last_out {
        None => Some(0.0),
        Some(t) if t + 2.0 * h < first_event => Some(t + h),
        Some(_) => None,
    };
    Metrics {
        robot,
        rms_sep: (s2 / n).sqrt(),
        max_sep: ms,
        rms_bearing: (b2 / n).sqrt(),
        max_bearing: mb,
        settling: settled,
        peak_load_sep: pls,
        peak_load_bearing: plb,
        peak_ref_sep: prs,
        peak_ref_bearing: prb,
        effort,
    }
}

/// Times at which the reference changes within `[0, t_end]`.
fn reference_changes(s: &Scenario) -> Vec<f64> {
    let mut out: Vec<f64> = s
        .reference
        .schedules()
        .iter()
        .flat_map(|(_, sch)| sch.iter().filter_map(|p| p.until))
        .filter(|t| *t > 0.0 && *t < s.duration)
        .collect();
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

fn pct(a: f64, b: f64) -> f64 {
    if b.abs() < 1e-300 {
        0.0
    } else {
        (a - b) / b
    }
}

/// Runs the experiments and writes the report; returns its path, or `None` if Ctrl-C stopped it.
pub fn run(args: &ReportArgs) -> anyhow::Result<Option<PathBuf>> {
    let interrupts = crate::interrupt::Interrupts::start();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut table = String::from(
        "| reference | variant | robot | RMS sep (m) | max sep (m) | RMS bearing (rad) | max bearing (rad) | settled (s) | peak sep after load (m) | peak bearing after load (rad) | peak sep after ref. changes (m) | peak bearing after ref. changes (rad) | effort ∫u² dt (V² s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut figures = String::new();
    let mut reading = String::new();
    for reference in ["wedge-right-angle", "wedge-s-curve"] {
        let base = Scenario::load(reference)?;
        let load_at = base.plant.load_change.map_or(5.0, |l| l.at);
        let mut by_variant: Vec<(&str, Vec<Metrics>)> = Vec::new();
        let mut changes = Vec::new();
        for (variant, label) in VARIANTS {
            let dir = args.out.join(format!("{reference}-{variant}"));
            let flags = ScenarioFlags {
                scenario: reference.to_string(),
                duration: args.duration.map(|d| d.min(base.duration)),
                no_nn: variant == "no-nn",
                no_load_change: variant == "no-load-change",
                ..ScenarioFlags::default()
            };
            let outcome = simulate::run(&RunConfig::new(flags.resolve()?, dir.clone()))?;
            if outcome.interrupted || interrupts.count() > 0 {
                return Ok(None);
            }
            crate::plot::plot_dir(&dir)?;
            if interrupts.count() > 0 {
                return Ok(None);
            }
            let scenario = Scenario::load(&dir.join("scenario.toml").display().to_string())?;
            changes = reference_changes(&scenario);
            let rows = lockstep::log::read_trajectory(&dir).map_err(|e| anyhow::anyhow!("{e}"))?;
            let ms: Vec<Metrics> = outcome
                .summary
                .robots
                .iter()
                .filter(|r| r.role == "follower")
                .map(|r| metrics(&rows, r.id, scenario.step, load_at, &changes))
                .collect();
            for m in &ms {
                let _ = writeln!(
                    table,
                    "| {reference} | {label} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.4e} |",
                    m.robot,
                    m.rms_sep,
                    m.max_sep,
                    m.rms_bearing,
                    m.max_bearing,
                    m.settling.map_or("not before the first event".into(), |t| format!("{t:.3}")),
                    m.peak_load_sep,
                    m.peak_load_bearing,
                    m.peak_ref_sep,
                    m.peak_ref_bearing,
                    m.effort
                );
            }
            let rel = |p: &str| rel_path(&args.out, &dir.join("plots").join(p));
            let _ = writeln!(
                figures,
                "### {reference}, {label}\n\n![trajectory]({}) ![separation]({})\n![bearing]({}) ![leader]({})\n![voltages]({}) ![adaptation]({})\n",
                rel("trajectory.png"),
                rel("separation.png"),
                rel("bearing.png"),
                rel("leader.png"),
                rel("voltages.png"),
                rel("adaptation.png"),
            );
            by_variant.push((variant, ms));
        }
        let _ = writeln!(
            reading,
            "{}",
            read_out(reference, load_at, &changes, &by_variant)
        );
    }
    let Some(links) = lossy_links(args, &interrupts)? else {
        return Ok(None);
    };
    let mut page = String::new();
    let _ = writeln!(
        page,
        "# The paper's experiments\n\n\
         Generated by `orchestrator report --out {}`{}; do not edit by hand. \
         Single-process reference runs (`orchestrator simulate`); the co-simulation gives the \
         same logs byte for byte. Each run directory holds its `trajectory.csv`, \
         `adaptation.csv`, `summary.json`, `scenario.toml` and `plots/`.\n\n\
         Metrics per follower over the whole run: RMS and largest separation error `|l_d - l_ij|` \
         and bearing error `|psi_d - psi_ij|`; *settled*: the time from which the follower stays \
         within {} cm and {} deg until the first event (the load change or a reference change); \
         peaks over the {} s after the load change at {} s and after each reference change; \
         control effort `∫ (u_r² + u_l²) dt`.\n\n## What the numbers show\n\n{reading}\n## Metrics\n\n{table}\n{links}\n## Figures\n\n{figures}",
        args.out.display(),
        args.duration.map_or(String::new(), |d| format!(" --duration {d}")),
        BAND_SEPARATION * 100.0,
        BAND_BEARING_DEG,
        WINDOW,
        5.0,
    );
    let path = args.out.join("report.md");
    std::fs::write(&path, page).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(Some(path))
}

/// Link delays (ticks) and loss probabilities of the lossy-link table.
const LINK_DELAYS: [u64; 5] = [0, 5, 20, 50, 100];
const LINK_DROPS: [f64; 3] = [0.0, 0.5, 0.9];
/// Seed of the losses in that table.
const LINK_SEED: u64 = 1;
/// Errors of the lossy-link table are taken from this time on, in s (after the start; half the
/// run for a run shorter than twice this).
const LINK_FROM: f64 = 2.0;

/// The s-curve with the full controller over delayed and lossy links (beyond the paper's
/// Assumption 2): how the followers' errors grow. `None` if Ctrl-C stopped it.
fn lossy_links(
    args: &ReportArgs,
    interrupts: &crate::interrupt::Interrupts,
) -> anyhow::Result<Option<String>> {
    let reference = "wedge-s-curve";
    let duration = args
        .duration
        .unwrap_or(f64::INFINITY)
        .min(Scenario::load(reference)?.duration);
    let from = LINK_FROM.min(duration / 2.0);
    let mut table = format!(
        "## Lossy links\n\n\
         Beyond the paper's Assumption 2 (a perfect link): {reference}, full controller, each \
         follower hearing its leader's `v, w, theta` `--link-delay` ticks late and losing each \
         share with probability `--link-drop` (seed {LINK_SEED}); a follower acts on the newest \
         share it has. Errors of both followers over t >= {from} s; the ratio is to the \
         perfect link.\n\n\
         | delay (ticks) | delay (ms) | drop probability | RMS sep (m) | max sep (m) | RMS bearing (rad) | max bearing (rad) | RMS sep / perfect |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    let mut perfect = None;
    let mut ratios = Vec::new();
    for delay in LINK_DELAYS {
        for drop in LINK_DROPS {
            if interrupts.count() > 0 {
                return Ok(None);
            }
            let flags = ScenarioFlags {
                scenario: reference.to_string(),
                duration: Some(duration),
                link_delay: Some(delay),
                link_drop: Some(drop),
                seed: Some(LINK_SEED),
                ..ScenarioFlags::default()
            };
            let scenario = flags.resolve()?;
            let mut run = crate::reference_run::ReferenceRun::new(&scenario);
            let mut rows = Vec::new();
            while run.step(&mut rows)? {}
            let (mut s2, mut b2, mut ms, mut mb, mut n) = (0.0, 0.0, 0.0f64, 0.0f64, 0usize);
            for f in rows
                .iter()
                .filter(|r| r.t >= from)
                .filter_map(|r| r.formation)
            {
                s2 += f.separation * f.separation;
                b2 += f.bearing * f.bearing;
                ms = ms.max(f.separation.abs());
                mb = mb.max(f.bearing.abs());
                n += 1;
            }
            let n = n.max(1) as f64;
            let rms_sep = (s2 / n).sqrt();
            let base = *perfect.get_or_insert(rms_sep);
            ratios.push((delay, drop, rms_sep / base));
            let _ = writeln!(
                table,
                "| {delay} | {} | {drop} | {rms_sep:.3e} | {ms:.3e} | {:.3e} | {mb:.3e} | {:.2} |",
                delay as f64 * scenario.step * 1e3,
                (b2 / n).sqrt(),
                rms_sep / base,
            );
        }
    }
    // A plain reading of the table, from its numbers.
    let ratio = |d: u64, p: f64| {
        ratios
            .iter()
            .find(|(rd, rp, _)| *rd == d && *rp == p)
            .map_or(f64::NAN, |r| r.2)
    };
    let worst_drop = LINK_DROPS[LINK_DROPS.len() - 1];
    let longest = LINK_DELAYS[LINK_DELAYS.len() - 1];
    let doubled = ratios
        .iter()
        .filter(|(_, p, r)| *p == 0.0 && *r >= 2.0)
        .map(|r| r.0)
        .min();
    let _ = writeln!(
        table,
        "\nReading: {} it is {:.1}x the perfect link's at a {longest}-tick delay. Losses matter far \
         less than delay: losing {:.0} % of the shares without delay raises it {:.2}x, since a \
         follower then acts on a share p/(1-p) = {:.0} ticks old on average (the newest it has); \
         with the {longest}-tick delay, {:.0} % lost gives {:.2}x.",

        doubled.map_or("The RMS separation error never doubles in this range;".to_string(), |d| {
            format!(
                "the RMS separation error doubles by a delay of {d} ticks ({} ms);",
                d as f64 * 1e3 * Scenario::load(reference).map_or(1e-3, |s| s.step)
            )
        }),
        ratio(longest, 0.0),
        worst_drop * 100.0,
        ratio(0, worst_drop),
        worst_drop / (1.0 - worst_drop),
        worst_drop * 100.0,
        ratio(longest, worst_drop),
    );
    Ok(Some(table))
}

fn rel_path(base: &Path, p: &Path) -> String {
    p.strip_prefix(base).unwrap_or(p).display().to_string()
}

/// Plain sentences comparing each variant with the full controller.
fn read_out(reference: &str, load_at: f64, changes: &[f64], v: &[(&str, Vec<Metrics>)]) -> String {
    let full = &v[0].1;
    let mut s = format!(
        "**{reference}** (reference changes at {} s, load change at {load_at} s):\n\n",
        changes
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (variant, ms) in &v[1..] {
        let what = if *variant == "no-nn" {
            "Without the NN estimate and the robust term"
        } else {
            "Without the load change"
        };
        let mut parts = Vec::new();
        let mut none = true;
        for (m, f) in ms.iter().zip(full) {
            let d = [
                ("RMS separation error", m.rms_sep, f.rms_sep, "m"),
                (
                    "peak separation error after the load change",
                    m.peak_load_sep,
                    f.peak_load_sep,
                    "m",
                ),
                (
                    "peak separation error after the reference changes",
                    m.peak_ref_sep,
                    f.peak_ref_sep,
                    "m",
                ),
                ("control effort", m.effort, f.effort, "V² s"),
            ];
            let listed: Vec<String> = d
                .iter()
                .map(|(name, now, was, unit)| {
                    let rel = pct(*now, *was);
                    let small = if *unit == "m" {
                        MEASURABLE_M
                    } else {
                        MEASURABLE_M * was.abs()
                    };
                    let measurable = rel.abs() >= MEASURABLE && (now - was).abs() >= small;
                    if *unit == "m" && measurable {
                        none = false;
                    }
                    if measurable {
                        format!(
                            "{name} {was:.3e} -> {now:.3e} {unit} ({:+.1} %)",
                            rel * 100.0
                        )
                    } else {
                        format!("{name} no measurable change ({was:.3e} -> {now:.3e} {unit})")
                    }
                })
                .collect();
            parts.push(format!("robot {}: {}", m.robot, listed.join(", ")));
        }
        let _ = writeln!(
            s,
            "- {what}: {}.{}\n",
            parts.join("; "),
            if none {
                " **No measurable difference** in the formation errors (each change under 1 % or under 0.1 mm): the kinematic and voltage feedback alone keep the formation here."
            } else {
                ""
            }
        );
    }
    s
}
