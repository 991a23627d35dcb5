//! `--log-format parquet` and `--log-every N`: the Parquet logs hold the CSV logs' values, bit
//! for bit, in `simulate` and in `spawn`; a thinned log keeps every N-th tick and the exact
//! summary; the figures draw from a Parquet run; a `kill -9` of the plant leaves whole parts.

use std::path::Path;
use std::time::{Duration, Instant};

use formation_tests::{
    bus_leftovers, deadline_after, orchestrator, parse_membership, read, Finished, Run, STOP_GRACE,
};
use lockstep::log::{read_adaptation, read_link, read_trajectory};

/// Every value of the per-tick logs of `dir`, as text that tells every bit of a float
/// (Rust's `Debug` of `f64`: shortest round trip, `-0.0` kept).
fn values(dir: &Path) -> [String; 3] {
    let t = read_trajectory(dir).unwrap_or_else(|e| panic!("{e}"));
    let a = read_adaptation(dir).unwrap_or_else(|e| panic!("{e}"));
    let l = read_link(dir).unwrap_or_else(|e| panic!("{e}"));
    [format!("{t:?}"), format!("{a:?}"), format!("{l:?}")]
}

/// A wedge of 4 robots on a delayed link (so `link` is kept), in `verb`, with `flags`.
fn wedge(verb: &str, name: &str, flags: &[&str]) -> Finished {
    let mut run = match verb {
        "simulate" => Run::simulate(name),
        _ => Run::spawn(name),
    }
    .robots(4)
    .formation("wedge")
    .duration(2.5)
    .link_delay(2);
    for f in flags {
        run = run.flag(f);
    }
    run.run()
}

#[test]
fn parquet_and_csv_logs_of_one_run_agree_in_every_value() {
    let csv = wedge("simulate", "parquet/agree-csv", &[]);
    let pq = wedge(
        "simulate",
        "parquet/agree-parquet",
        &["--log-format", "parquet"],
    );
    let sp = wedge("spawn", "parquet/agree-spawn", &["--log-format", "parquet"]);
    for dir in [&pq.out, &sp.out] {
        for name in ["trajectory", "adaptation", "link"] {
            assert!(dir
                .join(format!("{name}.parquet/part-00000.parquet"))
                .is_file());
            assert!(!dir.join(format!("{name}.csv")).exists(), "{name}.csv");
        }
    }
    let want = values(&csv.out);
    assert!(want[0].contains("formation: None") && want[0].contains("formation: Some"));
    assert_eq!(values(&pq.out), want, "simulate: parquet = csv");
    assert_eq!(values(&sp.out), want, "spawn: parquet = simulate's csv");
    for o in [&pq, &sp] {
        assert_eq!(
            read(&o.path("summary.json")),
            read(&csv.path("summary.json"))
        );
        assert_eq!(
            read(&o.path("membership.csv")),
            read(&csv.path("membership.csv"))
        );
    }
    // A CSV run into the same directory leaves no Parquet log behind.
    let again = Run::simulate("parquet/agree-parquet")
        .robots(4)
        .formation("wedge")
        .duration(0.5)
        .run();
    assert!(!again.out.join("trajectory.parquet").exists());
    assert!(again.out.join("trajectory.csv").is_file());
}

#[test]
fn log_every_keeps_every_nth_tick_and_an_unchanged_summary() {
    let full = wedge("simulate", "parquet/every-full", &[]);
    let all = read_trajectory(&full.out).unwrap();
    let last = all.last().unwrap().tick;
    for (verb, format) in [
        ("simulate", "csv"),
        ("simulate", "parquet"),
        ("spawn", "csv"),
        ("spawn", "parquet"),
    ] {
        let o = wedge(
            verb,
            &format!("parquet/every-{verb}-{format}"),
            &["--log-every", "10", "--log-format", format],
        );
        let rows = read_trajectory(&o.out).unwrap();
        let kept: Vec<_> = all.iter().filter(|r| r.tick % 10 == 0).copied().collect();
        assert_eq!(
            format!("{rows:?}"),
            format!("{kept:?}"),
            "{verb} {format}: every 10th tick, 0 to {last}"
        );
        let nn = read_adaptation(&o.out).unwrap();
        assert!(nn.iter().all(|r| r.tick % 10 == 0) && nn.len() == rows.len());
        let links = read_link(&o.out).unwrap();
        assert!(!links.is_empty() && links.iter().all(|r| r.tick % 10 == 0));
        assert_eq!(
            read(&o.path("summary.json")),
            read(&full.path("summary.json")),
            "{verb} {format}: summary.json of every tick"
        );
    }
    let bad = orchestrator(&["simulate", "--log-every", "0"]);
    assert_eq!(bad.code(), Some(2), "{}", bad.stderr);
    let bad = orchestrator(&["simulate", "--log-format", "json"]);
    assert_eq!(bad.code(), Some(2), "{}", bad.stderr);
}

#[test]
fn plot_draws_the_same_figures_from_a_parquet_run() {
    let csv = Run::simulate("parquet/plot-csv").duration(2.0).run();
    let pq = Run::simulate("parquet/plot-parquet")
        .duration(2.0)
        .flag("--log-format")
        .flag("parquet")
        .run();
    for o in [&csv, &pq] {
        let out = orchestrator(&["plot", o.out.to_str().unwrap()]);
        assert!(out.success(), "{}", out.stderr);
    }
    for fig in formation_tests::FIGURES {
        let svg = |o: &Finished| read(&o.out.join(format!("plots/{fig}.svg")));
        assert!(svg(&pq).contains("</svg>"));
        assert_eq!(svg(&pq), svg(&csv), "{fig}.svg");
    }
}

#[test]
fn kill_9_of_the_plant_with_parquet_leaves_readable_whole_parts() {
    let _alone = formation_tests::exclusive();
    let robots = 32;
    let mut bg = Run::spawn("parquet/kill9")
        .robots(robots)
        .formation("column")
        .duration(600.0)
        .flag("--log-format")
        .flag("parquet")
        .startup_timeout(30.0)
        .unchecked()
        .start();
    let kids = bg.wait_for_children();
    let plant = kids.iter().find(|(_, c)| c == "plant").expect("a plant").0;
    let out = bg.out().to_path_buf();
    let parts = |name: &str| lockstep::log::parquet::parts(&out.join(name)).unwrap_or_default();
    // Two parts of trajectory closed: the kill falls while a third is under way.
    let started = Instant::now();
    while parts("trajectory.parquet").len() < 2 {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no second part in 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    unsafe {
        libc::kill(plant as i32, libc::SIGKILL);
    }
    let o = bg.wait(deadline_after(STOP_GRACE));
    assert_eq!(o.code(), Some(1));
    assert!(
        o.stderr.contains("was killed by signal 9 (SIGKILL)"),
        "{}",
        o.stderr
    );
    // Every kept part reads, and the logs hold ticks 0 to N whole, every robot in each.
    let rows = read_trajectory(&out).unwrap_or_else(|e| panic!("{e}"));
    let nn = read_adaptation(&out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rows.len() % robots as usize, 0);
    let ticks = (rows.len() / robots as usize) as u64;
    assert!(ticks >= 2 * (lockstep::log::parquet::PART_ROWS as u64 / robots as u64));
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(
            (r.tick, r.robot),
            ((i / robots as usize) as u64, i as u32 % robots)
        );
    }
    assert_eq!(
        nn.iter().map(|r| (r.tick, r.robot)).collect::<Vec<_>>(),
        rows.iter().map(|r| (r.tick, r.robot)).collect::<Vec<_>>()
    );
    for name in ["trajectory.parquet", "adaptation.parquet"] {
        let hidden: Vec<_> = std::fs::read_dir(out.join(name))
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(hidden.is_empty(), "{name}: the part under way is gone");
    }
    assert_eq!(parts("trajectory.parquet"), {
        let mut a = parts("adaptation.parquet");
        for p in &mut a {
            *p = out.join("trajectory.parquet").join(p.file_name().unwrap());
        }
        a
    });
    let membership = parse_membership(&read(&out.join("membership.csv"))).unwrap();
    assert!(membership.iter().all(|r| r.tick < ticks));
    let kept = format!(
        "log kept in {}, adaptation.parquet, membership.csv (ticks 0 to {})",
        out.join("trajectory.parquet").display(),
        ticks - 1
    );
    assert!(o.stderr.contains(&kept), "names {kept:?}: {}", o.stderr);
    assert_eq!(bus_leftovers(o.sim()), Vec::<String>::new());
}
