//! Large formations in one process: `simulate` spreads a run of 256 robots or more over threads
//! (plant::parallel), formats its CSV rows and encodes its Parquet parts on them too, and its
//! logs are the same, byte for byte, for any number of them.

use formation_tests::{assert_same_output, Run};

fn tree(name: &str, robots: u32, threads: u32, format: &str) -> formation_tests::Finished {
    Run::simulate(name)
        .robots(robots)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.3)
        .arg("--threads", threads.to_string())
        .arg("--log-format", format)
        .run()
}

#[test]
fn a_large_tree_logs_the_same_bytes_on_one_thread_and_on_three() {
    let one = tree("scale-threads-1", 600, 1, "csv");
    let three = tree("scale-threads-3", 600, 3, "csv");
    assert_eq!(one.rows().len(), 600 * 301, "every robot, every tick");
    assert_same_output(&one, &three);
}

#[test]
fn a_large_tree_logs_the_same_parquet_bytes_on_one_thread_and_on_two_and_three() {
    let one = tree("scale-parquet-threads-1", 600, 1, "parquet");
    // 180,600 rows: parts of 65,536 rows and more close at tick boundaries, the last at the end.
    let parts = std::fs::read_dir(one.out.join("trajectory.parquet"))
        .unwrap()
        .count();
    assert_eq!(parts, 3, "two full parts and the last");
    for threads in [2, 3] {
        let other = tree(
            &format!("scale-parquet-threads-{threads}"),
            600,
            threads,
            "parquet",
        );
        assert_same_output(&one, &other);
    }
}

#[test]
fn simulate_holds_ten_thousand_robots_and_refuses_one_more() {
    let run = Run::simulate("scale-10k")
        .robots(10_000)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.002)
        .run();
    assert_eq!(run.rows().len(), 10_000 * 3);
    let refused = Run::simulate("scale-10k-plus-1")
        .robots(10_001)
        .formation("tree")
        .duration(0.002)
        .unchecked()
        .run();
    assert_eq!(refused.code(), Some(2));
    assert!(refused.stderr.contains("10000"), "{}", refused.stderr);
}
