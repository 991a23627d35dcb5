//! `orchestrator sweep`: a sweep's table equals separate `simulate` runs bit for bit; a sweep
//! killed half way and started again redoes nothing and ends with the same table; failed runs
//! are recorded and the others complete; a bad experiment is refused before anything runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use formation_tests::{
    children_of, orchestrator, orchestrator_command, process_alive, scratch_dir, wait_until,
    LOAD_MARGIN,
};

/// A results table: its header and its rows, as text.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Self {
        let mut r =
            csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let header = r.headers().unwrap().iter().map(String::from).collect();
        let rows = r
            .records()
            .map(|rec| rec.unwrap().iter().map(String::from).collect())
            .collect();
        Self { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.header))
    }

    fn get(&self, row: usize, name: &str) -> &str {
        &self.rows[row][self.col(name)]
    }

    fn f64(&self, row: usize, name: &str) -> f64 {
        let cell = self.get(row, name);
        cell.parse()
            .unwrap_or_else(|_| panic!("row {row}, `{name}`: `{cell}` is not a number"))
    }

    /// The rows without the wall-time column (the one that differs between two sweeps).
    fn without_wall_time(&self) -> Vec<Vec<String>> {
        let w = self.col("wall_time_s");
        self.rows
            .iter()
            .map(|r| {
                let mut r = r.clone();
                r.remove(w);
                r
            })
            .collect()
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn sweep(experiment: &Path, out: &Path, extra: &[&str]) -> formation_tests::Exit {
    let mut args = vec![
        "sweep",
        experiment.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    orchestrator(&args)
}

/// `sweep EXPERIMENT --out OUT --jobs 2 --no-figures`, started in the background.
fn start_sweep(experiment: &Path, out: &Path, stderr: Stdio) -> std::process::Child {
    orchestrator_command(&[
        "sweep",
        experiment.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
        "--no-figures",
    ])
    .stdout(Stdio::null())
    .stderr(stderr)
    .spawn()
    .unwrap()
}

const GRID: &str = r#"
name = "grid"
[base]
scenario = "wedge-s-curve"
[set]
duration = 0.5
[axes]
"link.drop_probability" = [0.0, 0.1, 0.3]
"link.delay_ticks" = [0, 2, 5, 10]
"link.seed" = { seeds = 5 }
[metrics]
keep = ["separation.rms", "bearing.max_abs", "max_abs_u", "position.rms"]
aggregate = ["mean", "max", "median", "min"]
per_robot = true
"#;

#[test]
fn a_3x4x5_sweep_equals_60_separate_simulate_runs_bit_for_bit() {
    let dir = scratch_dir("sweep/grid");
    let experiment = write(&dir, "grid.toml", GRID);
    let out = dir.join("out");
    let exit = sweep(&experiment, &out, &["--jobs", "2", "--keep", "summaries"]);
    assert!(exit.success(), "the sweep succeeds");
    let t = Table::read(&out.join("results.csv"));
    assert_eq!(t.rows.len(), 60);
    let mut seen = BTreeMap::new();
    for row in 0..60 {
        assert_eq!(t.get(row, "exit_code"), "0");
        assert_eq!(t.get(row, "run"), row.to_string());
        let (p, d, s) = (
            t.get(row, "link.drop_probability").to_string(),
            t.get(row, "link.delay_ticks").to_string(),
            t.get(row, "link.seed").to_string(),
        );
        assert!(
            seen.insert((p.clone(), d.clone(), s.clone()), row)
                .is_none(),
            "each point once"
        );
        let alone = dir.join(format!("alone/{row}"));
        let exit = orchestrator(&[
            "simulate",
            "--duration",
            "0.5",
            "--link-drop",
            &p,
            "--link-delay",
            &d,
            "--seed",
            &s,
            "--out",
            alone.to_str().unwrap(),
        ]);
        assert!(exit.success());
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(alone.join("summary.json")).unwrap())
                .unwrap();
        let robots = summary["robots"].as_array().unwrap();
        let value = |r: &serde_json::Value, metric: &str| match metric {
            "max_abs_u" => r["max_abs_u"].as_f64(),
            m => {
                let (signal, stat) = m.split_once('.').unwrap();
                r["errors"][signal][stat].as_f64()
            }
        };
        for metric in [
            "separation.rms",
            "bearing.max_abs",
            "max_abs_u",
            "position.rms",
        ] {
            let leaders = metric.starts_with("position");
            let values: Vec<f64> = robots
                .iter()
                .filter(|r| (r["role"] == "leader") == leaders)
                .map(|r| value(r, metric).unwrap())
                .collect();
            for r in robots.iter().filter(|r| (r["role"] == "leader") == leaders) {
                let column = format!("robot{}.{metric}", r["id"]);
                assert_eq!(
                    t.f64(row, &column).to_bits(),
                    value(r, metric).unwrap().to_bits(),
                    "row {row}, {column}"
                );
            }
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let n = sorted.len();
            let median = if n % 2 == 1 {
                sorted[n / 2]
            } else {
                (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
            };
            for (agg, want) in [
                ("mean", mean),
                ("max", max),
                ("min", min),
                ("median", median),
            ] {
                let column = format!("{metric}.{agg}");
                assert_eq!(
                    t.f64(row, &column).to_bits(),
                    want.to_bits(),
                    "row {row}, {column}"
                );
            }
        }
    }
    assert_eq!(seen.len(), 60);
    // --keep summaries: only the scenario, the summary and the record.
    let mut kept: Vec<String> = std::fs::read_dir(out.join("runs/0007"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    kept.sort();
    assert_eq!(kept, ["run.json", "scenario.toml", "summary.json"]);
    // A run alone from its own scenario.toml: the same summary.
    let again = dir.join("again");
    let scenario = out.join("runs/0007/scenario.toml");
    assert!(orchestrator(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        again.to_str().unwrap()
    ])
    .success());
    assert_eq!(
        std::fs::read(again.join("summary.json")).unwrap(),
        std::fs::read(out.join("runs/0007/summary.json")).unwrap()
    );
    // The figures: each metric's first aggregate against each non-seed axis, and a heat map.
    for f in [
        "separation.rms.mean-vs-link.delay_ticks.png",
        "separation.rms.mean-vs-link.drop_probability.svg",
        "separation.rms.mean-link.drop_probability-x-link.delay_ticks.png",
    ] {
        let path = out.join("figures").join(f);
        assert!(
            std::fs::metadata(&path)
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{}",
            path.display()
        );
    }
    assert!(out.join("results.parquet").is_file());
}

const LONG: &str = r#"
name = "resume"
[base]
[set]
duration = 8.0
[axes]
"follower_gains.k1" = [4.0, 5.0, 6.0, 7.0]
"link.seed" = { seeds = 6 }
[set.link]
drop_probability = 0.2
"#;

#[test]
fn a_sweep_killed_half_way_and_started_again_redoes_nothing_and_gives_the_same_table() {
    let dir = scratch_dir("sweep/resume");
    let experiment = write(&dir, "resume.toml", LONG);
    let out = dir.join("out");
    let records = |out: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(out.join("runs"))
            .map(|d| {
                d.filter_map(|e| {
                    let p = e.unwrap().path().join("run.json");
                    std::fs::read(&p).ok().map(|b| (p.display().to_string(), b))
                })
                .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let mut child = start_sweep(&experiment, &out, Stdio::null());
    let pid = child.id();
    // Half way: 12 of the 24 runs recorded (a run is about 0.2 s; a loaded machine may take a
    // few seconds each).
    wait_until("12 runs recorded", Duration::from_secs(120), || {
        (records(&out).len() >= 12).then_some(())
    });
    let running = children_of(pid);
    // SAFETY: kill(2) of the child this test started.
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let _ = child.wait();
    // Its runs die with it (SIGTERM on the sweep's death) and leave no record.
    for (kid, _) in &running {
        wait_until(
            &format!("run process {kid} to end"),
            LOAD_MARGIN * 5,
            || (!process_alive(*kid)).then_some(()),
        );
    }
    let before = records(&out);
    assert!(
        before.len() >= 12 && before.len() < 24,
        "{} of 24 recorded",
        before.len()
    );
    let exit = sweep(&experiment, &out, &["--jobs", "2"]);
    assert!(exit.success());
    assert!(
        exit.stderr
            .contains(&format!("({} finished before)", before.len())),
        "{}",
        exit.stderr
    );
    let after = records(&out);
    assert_eq!(after.len(), 24);
    for (path, bytes) in &before {
        let now = after.iter().find(|(p, _)| p == path).expect("kept");
        assert_eq!(&now.1, bytes, "{path} was not made again");
    }
    // The same table as a sweep never stopped (but for the wall times).
    let whole = dir.join("whole");
    assert!(sweep(&experiment, &whole, &["--jobs", "2", "--no-figures"]).success());
    assert_eq!(
        Table::read(&out.join("results.csv")).without_wall_time(),
        Table::read(&whole.join("results.csv")).without_wall_time()
    );
    // Started again once more: nothing to make, the same table.
    let exit = sweep(&experiment, &out, &["--no-figures"]);
    assert!(
        exit.success() && !exit.stderr.contains("to make"),
        "{}",
        exit.stderr
    );
}

#[test]
fn failed_runs_are_recorded_with_their_message_and_the_others_complete() {
    let dir = scratch_dir("sweep/failed");
    // k3 = 1e6 and 1e9 drive the follower past the plant's sanity bounds (a numerical fault).
    let experiment = write(
        &dir,
        "failing.toml",
        "[base]\n[set]\nduration = 1.0\n[axes]\n\"follower_gains.k3\" = [15.0, 1e6, 20.0, 1e9]\n",
    );
    let out = dir.join("out");
    let exit = sweep(&experiment, &out, &["--jobs", "2"]);
    assert_eq!(exit.code(), Some(1));
    assert!(
        exit.stderr.contains("error: 2 of 4 runs failed"),
        "{}",
        exit.stderr
    );
    let t = Table::read(&out.join("results.csv"));
    for (row, ok) in [(0, true), (1, false), (2, true), (3, false)] {
        if ok {
            assert_eq!(t.get(row, "exit_code"), "0");
            assert!(t.get(row, "message").is_empty());
            assert!(t.f64(row, "separation.rms.mean") > 0.0);
        } else {
            assert_eq!(t.get(row, "exit_code"), "1");
            assert!(
                t.get(row, "message").contains("numerical fault"),
                "{}",
                t.get(row, "message")
            );
            assert!(t.get(row, "separation.rms.mean").is_empty());
        }
    }
    // Started again: failed runs are finished too (their record stands); nothing is made.
    let exit = sweep(&experiment, &out, &["--no-figures"]);
    assert_eq!(exit.code(), Some(1));
    assert!(!exit.stderr.contains("to make"), "{}", exit.stderr);
}

#[test]
fn a_bad_experiment_is_refused_before_anything_runs_naming_the_axis() {
    let dir = scratch_dir("sweep/bad");
    for (text, says) in [
        (
            "[axes]\n\"link.dealy_ticks\" = [1, 2]\n",
            "axis `link.dealy_ticks`",
        ),
        (
            "[axes]\n\"link.drop_probability\" = [0.5, 2.0]\n",
            "axis `link.drop_probability` = 2.0",
        ),
        ("[axes]\n\"robots[9].pose.x\" = [1.0]\n", "no robot of id 9"),
        (
            "[axes]\n\"link.seed\" = { seeds = 0 }\n",
            "axis `link.seed`",
        ),
        (
            "[metrics]\nkeep = [\"speed.rms\"]\n",
            "unknown metric `speed.rms`",
        ),
        ("[sample]\nrandom = 0\n", "random = 0"),
    ] {
        let experiment = write(&dir, "bad.toml", &format!("[base]\n{text}"));
        let out = dir.join("out");
        let exit = sweep(&experiment, &out, &[]);
        assert_eq!(exit.code(), Some(2), "{text}");
        assert!(exit.stderr.contains(says), "{text}: {}", exit.stderr);
        assert!(
            exit.stderr.contains("bad.toml"),
            "names the file: {}",
            exit.stderr
        );
        assert!(!out.join("runs").exists(), "nothing ran for {text}");
    }
    let exit = orchestrator(&["sweep", dir.join("missing.toml").to_str().unwrap()]);
    assert_eq!(exit.code(), Some(2));
    assert!(
        exit.stderr.contains("cannot read the experiment file"),
        "{}",
        exit.stderr
    );
}

#[test]
fn a_spawn_sweep_gives_the_simulate_sweeps_metrics() {
    let dir = scratch_dir("sweep/spawn");
    let text = |runner: &str| {
        format!(
            "[base]\n[set]\nduration = 0.5\n[axes]\n\"link.delay_ticks\" = [0, 4]\n\
             \"link.seed\" = {{ seeds = 2 }}\n[set.link]\ndrop_probability = 0.2\n\
             [run]\nrunner = \"{runner}\"\n[metrics]\nper_robot = true\n"
        )
    };
    let mut tables = Vec::new();
    for runner in ["simulate", "spawn"] {
        let experiment = write(&dir, &format!("{runner}.toml"), &text(runner));
        let out = dir.join(runner);
        assert!(sweep(&experiment, &out, &["--jobs", "2", "--no-figures"]).success());
        // A spawn run writes what simulate writes, byte for byte.
        tables.push((
            Table::read(&out.join("results.csv")).without_wall_time(),
            std::fs::read(out.join("runs/0003/trajectory.csv")).unwrap(),
        ));
    }
    assert_eq!(tables[0].0, tables[1].0);
    assert_eq!(tables[0].1, tables[1].1);
}

#[test]
fn a_sweep_stopped_by_sigterm_exits_130_keeps_what_finished_and_goes_on_when_started_again() {
    let dir = scratch_dir("sweep/sigterm");
    let experiment = write(&dir, "resume.toml", LONG);
    let out = dir.join("out");
    let mut child = start_sweep(&experiment, &out, Stdio::piped());
    let pid = child.id();
    let recorded = |out: &Path| {
        (0..24)
            .filter(|i| out.join(format!("runs/{i:04}/run.json")).is_file())
            .count()
    };
    wait_until("3 runs recorded", Duration::from_secs(120), || {
        (recorded(&out) >= 3).then_some(())
    });
    let running = children_of(pid);
    // SAFETY: kill(2) of the child this test started.
    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    // The runs it stops end within their own Ctrl-C handling; the sweep then writes its table.
    let status = wait_until("the sweep to exit", LOAD_MARGIN * 10, || {
        child.try_wait().unwrap()
    });
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("goes on from there"), "{stderr}");
    for (kid, _) in &running {
        assert!(!process_alive(*kid), "run process {kid} outlived the sweep");
    }
    let t = Table::read(&out.join("results.csv"));
    let made = recorded(&out);
    assert!(made < 24, "{made}");
    let exit_codes = (0..24)
        .filter(|&r| !t.get(r, "exit_code").is_empty())
        .count();
    assert_eq!(exit_codes, made, "the table holds every finished run");
    let exit = sweep(&experiment, &out, &["--no-figures"]);
    assert!(exit.success());
    assert!(
        exit.stderr.contains(&format!("({made} finished before)")),
        "{}",
        exit.stderr
    );
}
