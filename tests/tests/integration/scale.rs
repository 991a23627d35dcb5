//! Large formations in one process: `simulate` spreads a run of 256 robots or more over threads
//! (plant::parallel), and its logs are the same, byte for byte, for any number of them.

use formation_tests::{assert_same_output, Run};

fn tree(name: &str, robots: u32, threads: u32) -> formation_tests::Finished {
    Run::simulate(name)
        .robots(robots)
        .formation("tree")
        .arg("--law", "trail")
        .duration(0.3)
        .arg("--threads", threads.to_string())
        .run()
}

#[test]
fn a_large_tree_logs_the_same_bytes_on_one_thread_and_on_three() {
    let one = tree("scale-threads-1", 600, 1);
    let three = tree("scale-threads-3", 600, 3);
    assert_eq!(one.rows().len(), 600 * 301, "every robot, every tick");
    assert_same_output(&one, &three);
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
