//! `orchestrator bench` on a tiny configuration: the JSON has its shape and sane numbers.
//! No timing is asserted (speed belongs to the bench command itself).

use formation_tests::{bus_leftovers, orchestrator, orchestrator_with_pid, read, scratch_dir, Run};

#[test]
fn a_tiny_bench_writes_every_field_positive_and_ordered() {
    let dir = scratch_dir("bench");
    let json = dir.join("bench.json");
    let out = orchestrator(&[
        "bench",
        "--robots",
        "1,3",
        "--ticks",
        "50",
        "--warmup",
        "10",
        "--repeat",
        "1",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.success());
    let table = &out.stdout;
    assert!(table.contains("| transport | wait | N | p50 µs"), "{table}");
    // The short answer comes first, a line per N, before the table; then the load average.
    assert!(
        table.starts_with("Short answer: how long a 20 s simulated run takes"),
        "{table}"
    );
    let at = |what: &str| {
        table
            .find(what)
            .unwrap_or_else(|| panic!("no `{what}` in {table}"))
    };
    assert!(at("- N = 1: ") < at("- N = 3: "), "{table}");
    assert!(at("- N = 3: ") < at("| transport |"), "{table}");
    assert!(
        at("load average (1 / 5 / 15 min): ") < at("| transport |"),
        "{table}"
    );
    for line in table.lines().filter(|l| l.starts_with("- N = ")) {
        assert!(
            line.contains(" s (") && line.contains("ticks/s") && line.contains("x real time"),
            "{line}"
        );
        assert!(line.contains("the bare transport alone"), "{line}");
    }
    let v: serde_json::Value = serde_json::from_str(&read(&json)).unwrap();
    // The load average before and after, as /proc/loadavg has it: three non-negative numbers.
    for key in ["load_before", "load_after"] {
        for k in ["one_min", "five_min", "fifteen_min"] {
            let l = v[key][k]
                .as_f64()
                .unwrap_or_else(|| panic!("{key}.{k} in {}", v[key]));
            assert!((0.0..1e4).contains(&l), "{key}.{k} = {l}");
        }
    }
    let answers = v["short_answer"].as_array().expect("a short answer");
    assert_eq!(answers.len(), 2, "{answers:?}");
    for (a, n) in answers.iter().zip([1, 3]) {
        assert_eq!(a["robots"], n, "{a}");
        assert_eq!(
            (a["transport"].as_str(), a["wait"].as_str()),
            (Some("iceoryx2"), Some("auto"))
        );
        let f = |k: &str| a[k].as_f64().unwrap_or_else(|| panic!("{k} in {a}"));
        assert!(
            f("ticks_per_s") > 0.0 && f("wall_s_per_20s_run") > 0.0,
            "{a}"
        );
        // 20 s at 1 ms: 20000 ticks at the row's rate.
        let want = 20000.0 / f("ticks_per_s");
        assert!((f("wall_s_per_20s_run") - want).abs() < 1e-6 * want, "{a}");
        assert!(f("bare_wall_s_per_20s_run") > 0.0, "{a}");
        assert!(
            f("overhead_us_per_tick").is_finite() && f("overhead_p50_us").is_finite(),
            "{a}"
        );
    }
    let m = &v["machine"];
    for key in ["cpu_model", "kernel", "git_commit"] {
        assert!(
            m[key].as_str().is_some_and(|s| !s.is_empty()),
            "machine.{key}: {m}"
        );
    }
    assert!(m["cores"].as_u64().unwrap() >= 1);
    let results = v["results"].as_array().unwrap();
    // 2 robot counts x (iceoryx2, bare and uds in 3 wait policies, plus in-process).
    assert_eq!(results.len(), 2 * 10);
    for r in results {
        for key in ["transport", "wait"] {
            assert!(r[key].is_string(), "{key} in {r}");
        }
        assert!(
            ["iceoryx2", "bare", "uds", "in-process"].contains(&r["transport"].as_str().unwrap())
        );
        assert_eq!(r["ticks"], 50);
        assert!(r["robots"].as_u64().unwrap() >= 1);
        let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
        for k in [
            "p50_us",
            "p90_us",
            "p99_us",
            "p999_us",
            "max_us",
            "ticks_per_s",
            "realtime_factor",
            "cpu_s_per_tick",
        ] {
            assert!(f(k) > 0.0, "{k} = {} in {r}", f(k));
        }
        assert!(
            f("p50_us") <= f("p90_us") && f("p90_us") <= f("p99_us"),
            "{r}"
        );
        assert!(
            f("p99_us") <= f("p999_us") && f("p999_us") <= f("max_us"),
            "{r}"
        );
        assert!((f("realtime_factor") - f("ticks_per_s") * 0.001).abs() < 1e-6 * f("ticks_per_s"));
    }
}

/// Every transport runs the same lockstep: each benchmarked run's log equals the reference run's
/// (the bare transport, which has no maths, writes none).
#[test]
fn every_transport_writes_the_reference_log() {
    let dir = scratch_dir("bench-logs");
    let keep = dir.join("runs");
    let out = orchestrator(&[
        "bench",
        "--robots",
        "3",
        "--ticks",
        "90",
        "--warmup",
        "10",
        "--repeat",
        "1",
        "--keep",
        keep.to_str().unwrap(),
    ]);
    assert!(out.success());
    // 100 ticks: 0 to 99.
    let reference = Run::simulate("bench-logs/reference").duration(0.099).run();
    let want = reference.file("trajectory.csv");
    let mut runs = 0;
    for entry in std::fs::read_dir(&keep).unwrap().flatten() {
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        if entry.file_name().to_string_lossy().starts_with("bare-") {
            assert!(
                !path.join("trajectory.csv").exists(),
                "{} has a log",
                path.display()
            );
            continue;
        }
        runs += 1;
        let got = read(&path.join("trajectory.csv"));
        assert!(
            got == want,
            "{} differs from the reference run",
            path.display()
        );
        assert!(read(&path.join("adaptation.csv")) == reference.file("adaptation.csv"));
    }
    assert_eq!(runs, 7, "3 iceoryx2 + 3 uds + 1 in-process runs");
}

/// The bare row (the iceoryx2 lockstep without maths or logging) is measured beside the
/// iceoryx2 row, and its run removes every service and node of its simulation
/// (`bench-bare-PID`; the iceoryx2 row's is `bench-PID`), and with them their /dev/shm segments.
#[test]
fn the_bare_row_is_measured_and_leaves_nothing_on_the_bus() {
    let dir = scratch_dir("bench-bare");
    let json = dir.join("bench.json");
    let (pid, out) = orchestrator_with_pid(&[
        "bench",
        "--robots",
        "3",
        "--transport",
        "bare,iceoryx2",
        "--ticks",
        "200",
        "--warmup",
        "20",
        "--repeat",
        "1",
        "--wait",
        "spin",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.success());
    let table = &out.stdout;
    assert!(table.contains("| bare | spin | 3 |"), "{table}");
    assert!(table.contains("Stack overhead"), "{table}");
    let v: serde_json::Value = serde_json::from_str(&read(&json)).unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 2, "{results:?}");
    let bare = results
        .iter()
        .find(|r| r["transport"] == "bare")
        .unwrap_or_else(|| panic!("no bare row in {results:?}"));
    assert_eq!(bare["robots"], 3);
    assert_eq!(bare["wait"], "spin");
    assert_eq!(bare["ticks"], 200);
    assert_eq!(bare["warmup_ticks"], 20);
    let p50 = bare["p50_us"].as_f64().unwrap();
    assert!(p50 > 0.0, "bare p50 = {p50}");
    for k in ["ticks_per_s", "cpu_s_per_tick"] {
        assert!(bare[k].as_f64().unwrap() > 0.0, "{k} in {bare}");
    }
    for sim in [format!("bench-bare-{pid}"), format!("bench-{pid}")] {
        assert_eq!(bus_leftovers(&sim), Vec::<String>::new(), "left by `{sim}`");
    }
}
