//! `orchestrator bench` on a tiny configuration: the JSON has its shape and sane numbers.
//! No timing is asserted (speed belongs to the bench command itself).

use formation_tests::{orchestrator, read, scratch_dir, Run};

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
    let v: serde_json::Value = serde_json::from_str(&read(&json)).unwrap();
    let m = &v["machine"];
    for key in ["cpu_model", "kernel", "git_commit"] {
        assert!(
            m[key].as_str().is_some_and(|s| !s.is_empty()),
            "machine.{key}: {m}"
        );
    }
    assert!(m["cores"].as_u64().unwrap() >= 1);
    let results = v["results"].as_array().unwrap();
    // 2 robot counts x (iceoryx2 and uds in 3 wait policies, plus in-process).
    assert_eq!(results.len(), 2 * 7);
    for r in results {
        for key in ["transport", "wait"] {
            assert!(r[key].is_string(), "{key} in {r}");
        }
        assert!(["iceoryx2", "uds", "in-process"].contains(&r["transport"].as_str().unwrap()));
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

/// Every transport runs the same lockstep: each benchmarked run's log equals the reference run's.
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
