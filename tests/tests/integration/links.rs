//! Lossy leader-follower links (beyond the paper's Assumption 2): `--link-delay`,
//! `--link-drop` and `--seed`, the same in both runs, byte for byte, with `link.csv` saying
//! which share each follower used.

use formation_tests::{
    assert_whole_ticks, bus_leftovers, parse_link, read, reference_rows, reference_rows_of, Run,
};
use indoc::indoc;
use test_case::test_case;

/// `(tick, robot, leader, sent)` of every row of a `link.csv`.
fn link_rows(path: &std::path::Path) -> Vec<(u64, u32, u32, Option<u64>)> {
    // The reader checks the header and that age_ticks = tick - sent_tick.
    parse_link(&read(path))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .into_iter()
        .map(|r| (r.tick, r.robot, r.leader, r.sent))
        .collect()
}

#[test]
fn a_delayed_and_lossy_link_is_the_same_in_both_runs() {
    let lossy = |run: Run| {
        run.duration(5.0)
            .link_delay(20)
            .link_drop(0.3)
            .seed(11)
            .run()
    };
    let a = lossy(Run::simulate("links-both-runs/simulate"));
    let b = lossy(Run::spawn("links-both-runs/spawn").robots(3));
    for f in [
        "trajectory.csv",
        "adaptation.csv",
        "link.csv",
        "summary.json",
    ] {
        assert!(
            std::fs::read(a.path(f)).unwrap() == std::fs::read(b.path(f)).unwrap(),
            "{f} differs between simulate and spawn"
        );
    }
    assert_eq!(bus_leftovers(b.sim()), Vec::<String>::new());
    // The resolved scenario carries the link and reproduces the run.
    let scenario = a.file("scenario.toml");
    assert!(
        scenario.contains("[link]\ndelay_ticks = 20\ndrop_probability = 0.3\nseed = 11\n"),
        "{scenario}"
    );
    let c = Run::simulate("links-both-runs/again")
        .scenario(a.path("scenario.toml"))
        .run();
    assert_eq!(c.file("link.csv"), a.file("link.csv"));
    assert_whole_ticks(&a.path("link.csv"), &[1, 2]);

    // What the followers heard: nothing for the first 20 ticks, then shares at least 20 ticks
    // old; with 30 % lost, ages beyond 20 follow the geometric law: P(age > 20 + j) = 0.3^(j+1).
    let rows = link_rows(&a.path("link.csv"));
    assert_eq!(rows.len(), 2 * 5001);
    let mut older = [0usize; 3];
    let mut heard = 0usize;
    for &(tick, robot, leader, sent) in &rows {
        assert_eq!(leader, 0, "robot {robot} follows robot 0");
        match sent {
            None => assert!(tick < 20 + 30, "nothing heard at tick {tick}"),
            Some(sent) => {
                let age = tick - sent;
                assert!(age >= 20, "tick {tick}: age {age} below the delay");
                heard += 1;
                for (j, n) in older.iter_mut().enumerate() {
                    *n += usize::from(age > 20 + j as u64);
                }
            }
        }
    }
    for (j, n) in older.iter().enumerate() {
        let (got, want) = (*n as f64 / heard as f64, 0.3f64.powi(j as i32 + 1));
        assert!(
            (got - want).abs() < 0.02,
            "P(age > {}) = {got}, expected {want}",
            20 + j
        );
    }
}

#[test]
fn a_perfect_link_is_the_paper_and_writes_no_link_log() {
    let paper = reference_rows("wedge-s-curve", Some(2.0));
    let explicit = reference_rows_of(&[
        "--duration",
        "2",
        "--link-delay",
        "0",
        "--link-drop",
        "0",
        "--seed",
        "5",
    ]);
    assert_eq!(paper, explicit);
    let run = Run::simulate("links-perfect").duration(1.0).run();
    assert!(!run.path("link.csv").exists());
}

#[test]
fn formation_error_grows_with_delay_and_losses() {
    // RMS separation error of the followers over 2 <= t <= 20 s of the s-curve.
    let rms = |flags: &[&str]| {
        let rows = reference_rows_of(flags);
        let errs: Vec<f64> = rows
            .iter()
            .filter(|r| r.t >= 2.0)
            .filter_map(|r| r.formation.map(|f| f.separation))
            .collect();
        (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt()
    };
    let perfect = rms(&[]);
    let delayed = [5, 20, 50].map(|d| rms(&["--link-delay", &d.to_string()]));
    let lossy = [0.5, 0.9].map(|p| rms(&["--link-drop", &p.to_string(), "--seed", "1"]));
    eprintln!("perfect {perfect:e}, delay 5/20/50 ticks {delayed:?}, drop 0.5/0.9 {lossy:?}");
    assert!(perfect < delayed[0] && delayed[0] < delayed[1] && delayed[1] < delayed[2]);
    assert!(perfect < lossy[0] && lossy[0] < lossy[1]);
}

/// Where a bad link value is given.
enum Bad {
    /// A flag and its value.
    Flag(&'static str, &'static str),
    /// Lines appended to the s-curve scenario file.
    InScenario(&'static str),
}

#[test_case(
    Bad::Flag("--link-drop", "1.5"),
    "invalid value '1.5' for '--link-drop <PROBABILITY>': 1.5 is not a probability in [0, 1]"
    ; "a drop probability above 1"
)]
#[test_case(
    Bad::Flag("--link-drop", "NaN"),
    "'--link-drop <PROBABILITY>': NaN is not a probability in [0, 1]"
    ; "a drop probability of NaN"
)]
#[test_case(
    Bad::Flag("--link-delay", "-3"),
    "invalid value '-3' for '--link-delay <TICKS>'"
    ; "a negative delay"
)]
#[test_case(Bad::Flag("--seed", "x"), "--seed <S>" ; "a seed that is not a number")]
#[test_case(
    Bad::InScenario(indoc! {"
        [link]
        drop_probability = -0.1
    "}),
    "link.drop_probability: must be in [0, 1] (got -0.1)"
    ; "a negative drop probability in the scenario file"
)]
fn bad_link_values_are_refused_naming_the_flag_or_field(bad: Bad, want: &str) {
    let o = match bad {
        Bad::Flag(flag, value) => {
            let name = format!("links-bad/{}-{value}", flag.trim_start_matches("--"));
            Run::simulate(&name).arg(flag, value).unchecked().run()
        }
        Bad::InScenario(lines) => {
            let run = Run::simulate("links-bad/scenario").unchecked();
            let file = run.dir().join("bad-link.toml");
            let base = read(std::path::Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../scenarios/wedge-s-curve.toml"
            )));
            std::fs::write(&file, format!("{base}\n{lines}")).unwrap();
            run.scenario(&file).run()
        }
    };
    assert_eq!(o.code(), Some(2));
    let err = &o.stderr;
    assert!(err.contains(want), "{err}");
}
