//! Controllers that users write: a law outside this workspace (the example crate
//! `agents/examples/slot-tracker`, built on the agent SDK) controls a robot of the paper's wedge
//! through `spawn`, in the same lockstep; `simulate` refuses it by name.

use std::path::Path;
use std::time::Duration;

use formation_tests::{
    add_follower_to, bin_dir, cargo_build, orchestrator, parse_adaptation, read, scratch_dir,
    slot_tracker, wrap, Run, TrajectoryRow,
};

const FRONT_OFFSET: f64 = 0.25;

/// The example's scenario (`agents/examples/slot-tracker/wedge.toml`: the paper's s-curve wedge
/// with robot 2 run by `slot-tracker`, found in PATH), `duration` s long.
fn wedge_with_slot_tracker(dir: &Path, duration: f64) -> std::path::PathBuf {
    let text = read(&example_dir().join("wedge.toml"));
    assert!(
        text.contains("agent = { command = [\"slot-tracker\"] }"),
        "{text}"
    );
    let text = text.replace("duration = 20.0", &format!("duration = {duration}"));
    let path = dir.join("wedge-slot-tracker.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn example_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../agents/examples/slot-tracker")
}

/// PATH with the folder of the built `slot-tracker` first, as the example's README has it.
fn path_with_slot_tracker() -> String {
    let dir = slot_tracker().parent().unwrap().to_path_buf();
    let rest = std::env::var_os("PATH").unwrap_or_default();
    std::env::join_paths(std::iter::once(dir).chain(std::env::split_paths(&rest)))
        .unwrap()
        .into_string()
        .unwrap()
}

/// The slot error of a follower with slot `(separation, bearing)`, in its own frame, from the
/// logged states of it and its leader: `p* - p_j` with `p* = c_i + l_d e(theta_i + psi_d)` and
/// `p_j = c_j + d e(theta_j)`.
fn slot_error(leader: &TrajectoryRow, follower: &TrajectoryRow, bearing: f64) -> [f64; 2] {
    let (l, f) = (&leader.state, &follower.state);
    let ex = l.x + 2.0 * (l.theta + bearing).cos() - (f.x + FRONT_OFFSET * f.theta.cos());
    let ey = l.y + 2.0 * (l.theta + bearing).sin() - (f.y + FRONT_OFFSET * f.theta.sin());
    [
        f.theta.cos() * ex + f.theta.sin() * ey,
        -f.theta.sin() * ex + f.theta.cos() * ey,
    ]
}

#[test]
fn the_slot_tracker_example_runs_its_wedge_and_does_what_it_should() {
    // The example's own scenario file, as its README runs it.
    let run = Run::spawn("own-slot-tracker")
        .scenario(example_dir().join("wedge.toml"))
        .duration(6.0)
        .tick_timeout(5.0)
        .env("PATH", &path_with_slot_tracker())
        .run();
    let rows = run.rows();
    assert_eq!(rows.len(), 3 * 6001, "every robot, every tick");
    let bearing = (-120f64).to_radians();
    let mut worst_late = 0.0f64;
    for tick in rows.chunks(3) {
        let (leader, follower) = (&tick[0], &tick[2]);
        assert_eq!((leader.robot, follower.robot), (0, 2));
        // What the law logs is its slot error, as the geometry of the logged states gives it.
        let want = slot_error(leader, follower, bearing);
        let e = follower.e.expect("the slot tracker reports its errors");
        assert!((e[0] - want[0]).abs() < 1e-9, "tick {}: e1", follower.tick);
        assert!((e[1] - want[1]).abs() < 1e-9, "tick {}: e2", follower.tick);
        let heading = wrap(leader.state.theta - follower.state.theta);
        assert!((e[2] - heading).abs() < 1e-9, "tick {}: e3", follower.tick);
        if follower.t >= 2.0 {
            worst_late = worst_late.max(want[0].hypot(want[1]));
        }
    }
    // It holds its slot: measured 4 mm at worst from t = 2 s on (1.2 m at the start).
    assert!(worst_late < 0.02, "slot error after 2 s: {worst_late} m");
    // The other robots keep the paper's law.
    assert!(rows[0].e.is_some() && rows[1].e.is_some());
    // It reports no adaptive estimates: its adaptation.csv cells stay empty.
    let adaptation = run.file("adaptation.csv");
    let mine: Vec<_> = parse_adaptation(&adaptation)
        .unwrap()
        .into_iter()
        .filter(|r| r.robot == 2)
        .collect();
    assert_eq!(mine.len(), 6001);
    assert!(
        mine.iter()
            .all(|r| r.w1_norm.is_none() && r.w2_norm.is_none() && r.rho_hat.is_none()),
        "{:?}",
        mine[0]
    );
    // The resolved scenario keeps the robot's law, parameters and process.
    let resolved = run.file("scenario.toml");
    assert!(resolved.contains("slot-tracker"), "{resolved}");
}

#[test]
fn simulate_refuses_a_robot_that_runs_in_its_own_process() {
    let dir = scratch_dir("own-simulate");
    let scenario = wedge_with_slot_tracker(&dir, 1.0);
    let out = orchestrator(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(out.code(), Some(2), "bad input");
    assert!(
        out.stderr
            .contains("robot 2 is controlled by its own process")
            && out.stderr.contains("run this scenario with `spawn`"),
        "{}",
        out.stderr
    );
}

#[test]
fn a_law_the_built_in_agent_does_not_know_is_refused_without_an_agent_command() {
    let dir = scratch_dir("own-unknown-law");
    let text = read(&wedge_with_slot_tracker(&dir, 1.0));
    let without_agent: String = text
        .lines()
        .filter(|l| !l.starts_with("agent = "))
        .map(|l| format!("{l}\n"))
        .collect();
    let path = dir.join("no-agent.toml");
    std::fs::write(&path, without_agent).unwrap();
    let out = orchestrator(&[
        "spawn",
        "--scenario",
        path.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(out.code(), Some(2));
    assert!(
        out.stderr
            .contains("robot 2: unknown controller `slot-tracker` (known: paper, paper-no-nn, trail; a law of your own needs `agent = { command = [...] }`)"),
        "{}",
        out.stderr
    );
}

#[test]
fn a_follower_of_its_own_process_joins_a_running_simulation_with_add_follower_command() {
    let tracker = slot_tracker();
    // 5 s of wall time: room for the join and for the joiner to settle.
    let mut bg = Run::spawn("own-join")
        .robots(3)
        .duration(10.0)
        .realtime(2.0)
        .wait("block")
        .start();
    let sim = bg.sim().to_string();
    // The simulation answers once its orchestrator has created the services.
    let add = add_follower_to(
        &sim,
        &[
            "--leader",
            "1",
            "--bearing",
            "180",
            "--command",
            tracker.to_str().unwrap(),
        ],
    );
    assert!(add.success(), "{}", add.stderr);
    assert!(add.stdout.contains("robot 3 (pid"), "{}", add.stdout);
    let out = bg.wait(Duration::from_secs(60));
    let joiner: Vec<TrajectoryRow> = out.rows().into_iter().filter(|r| r.robot == 3).collect();
    assert!(!joiner.is_empty(), "the joiner is logged");
    // Its own law's errors are logged, and it takes its place behind robot 1.
    assert!(joiner.iter().all(|r| r.e.is_some()));
    let settled = joiner
        .iter()
        .find(|r| r.formation.unwrap().separation.abs() < 0.02)
        .expect("the joiner settles");
    assert!(
        settled.t - joiner[0].t < 3.0,
        "took {} s",
        settled.t - joiner[0].t
    );
}

/// The recipe "from an empty folder" of README.md (or of the docs page it moved to), between
/// its `recipe:own-rust-law` markers: the dependency line, `src/main.rs` and the scenario lines.
struct Recipe {
    dependency: String,
    main_rs: String,
    scenario_lines: String,
}

fn recipe() -> Recipe {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut pages = vec![root.join("README.md")];
    pages.extend(
        std::fs::read_dir(root.join("docs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "md")),
    );
    let (begin, end) = (
        "<!-- recipe:own-rust-law:begin -->",
        "<!-- recipe:own-rust-law:end -->",
    );
    let text = pages
        .iter()
        .map(|p| read(p))
        .find(|t| t.contains(begin))
        .expect("README or a docs page holds the recipe");
    let inside = &text[text.find(begin).unwrap()..text.find(end).expect("its end marker")];
    let block = |lang: &str| -> String {
        let fence = format!("```{lang}\n");
        let at = inside
            .find(&fence)
            .unwrap_or_else(|| panic!("a ```{lang} block"))
            + fence.len();
        inside[at..at + inside[at..].find("```").unwrap()].to_string()
    };
    let dependency = block("sh")
        .lines()
        .find_map(|l| l.strip_prefix("echo '")?.split_once("' >> Cargo.toml"))
        .expect("the dependency line appended to Cargo.toml")
        .0
        .to_string();
    Recipe {
        dependency,
        main_rs: block("rust"),
        scenario_lines: block("toml"),
    }
}

#[test]
fn the_readme_recipe_builds_a_law_outside_the_checkout_that_runs_in_the_wedge() {
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap();
    // Outside the checkout (the scratch directories are inside its target directory).
    let folder = std::env::temp_dir().join(format!("formation-recipe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    assert!(!folder.starts_with(&checkout));
    let recipe = recipe();
    let cargo = option_env!("CARGO").unwrap_or("cargo");
    let new = std::process::Command::new(cargo)
        .args(["new", "--vcs", "none", "limited"])
        .current_dir(&folder)
        .output()
        .unwrap();
    assert!(
        new.status.success(),
        "{}",
        String::from_utf8_lossy(&new.stderr)
    );
    let krate = folder.join("limited");
    let manifest = krate.join("Cargo.toml");
    let dependency = recipe
        .dependency
        .replace("/path/to/formation", checkout.to_str().unwrap());
    let mut toml = read(&manifest);
    toml.push_str(&format!("{dependency}\n"));
    std::fs::write(&manifest, toml).unwrap();
    std::fs::write(krate.join("src/main.rs"), &recipe.main_rs).unwrap();
    // Built as the recipe says, but into this target directory with this checkout's lock file,
    // so that the test reuses the workspace's compiled dependencies instead of building iceoryx2
    // again (a user's own `target/` takes a few minutes more, once).
    std::fs::copy(checkout.join("Cargo.lock"), krate.join("Cargo.lock")).unwrap();
    cargo_build(
        &[
            std::ffi::OsStr::new("--offline"),
            std::ffi::OsStr::new("--manifest-path"),
            manifest.as_os_str(),
        ],
        "the recipe's agent",
    );
    let exe = bin_dir().join("limited");
    assert!(exe.exists(), "{} was not built", exe.display());

    // The paper's wedge, 3 s, with robot 2 under the recipe's law at `limit`.
    let dir = scratch_dir("own-recipe");
    let wedge = read(&checkout.join("scenarios/wedge-s-curve.toml"))
        .replace("duration = 20.0", "duration = 3.0");
    let robot2 = "friction = { mu1 = 0.9, mu2 = 0.8, mu3 = 0.2, mu4 = 0.6 }";
    assert!(wedge.contains(robot2), "robot 2 of the paper's wedge");
    let with_limit = |limit: f64| {
        let lines = recipe
            .scenario_lines
            .replace(
                "/path/to/limited/target/release/limited",
                exe.to_str().unwrap(),
            )
            .replace("limit = 100.0", &format!("limit = {limit:?}"));
        let path = dir.join(format!("wedge-limited-{limit}.toml"));
        std::fs::write(&path, wedge.replace(robot2, &format!("{robot2}\n{lines}"))).unwrap();
        path
    };
    let plain = dir.join("wedge.toml");
    std::fs::write(&plain, &wedge).unwrap();
    let paper = Run::simulate("own-recipe-paper").scenario(&plain).run();

    // A limit it never reaches: the paper's run, byte for byte.
    let loose = Run::spawn("own-recipe-loose")
        .scenario(with_limit(1e9))
        .tick_timeout(5.0)
        .run();
    assert!(
        loose.file("trajectory.csv") == paper.file("trajectory.csv"),
        "with a limit never reached, the recipe's law is the paper's"
    );

    // 100 V: the paper's law asks robot 2 for -171 V at tick 0 (docs/model.md §8).
    let limited = Run::spawn("own-recipe-100")
        .scenario(with_limit(100.0))
        .tick_timeout(5.0)
        .run();
    let rows: Vec<TrajectoryRow> = limited
        .rows()
        .into_iter()
        .filter(|r| r.robot == 2)
        .collect();
    assert_eq!(rows.len(), 3001, "every tick");
    assert!(
        (rows[0].u[0] - -10.6835732228).abs() < 1e-6,
        "{:?}",
        rows[0].u
    );
    assert_eq!(rows[0].u[1], -100.0);
    assert!(
        rows.iter().all(|r| r.u.iter().all(|u| u.abs() <= 100.0)),
        "every voltage within the limit"
    );
    let _ = std::fs::remove_dir_all(&folder);
}

/// The paper's s-curve wedge, `duration` s long, written to `folder/wedge.toml` with robot 2 run
/// by `sh own-agent.sh` (a neighbour of the file, which the caller writes); also the plain
/// wedge's text.
fn wedge_with_own_agent_script(folder: &Path, duration: f64) -> (std::path::PathBuf, String) {
    let wedge = read(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/wedge-s-curve.toml"
    )))
    .replace("duration = 20.0", &format!("duration = {duration:?}"));
    let robot2 = "friction = { mu1 = 0.9, mu2 = 0.8, mu3 = 0.2, mu4 = 0.6 }";
    let own = folder.join("wedge.toml");
    std::fs::write(
        &own,
        wedge.replace(
            robot2,
            &format!("{robot2}\nagent = {{ command = [\"sh\", \"own-agent.sh\"] }}"),
        ),
    )
    .unwrap();
    (own, wedge)
}

#[test]
fn a_relative_agent_command_names_files_beside_the_scenario_wherever_spawn_is_started() {
    // A scenario in a folder of its own whose robot 2 runs `sh own-agent.sh` (a neighbour of
    // the file, named relatively), which starts the built-in agent: spawn is started elsewhere.
    let dir = scratch_dir("own-relative-files").canonicalize().unwrap();
    let folder = dir.join("experiment");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(
        folder.join("own-agent.sh"),
        format!("exec '{}' \"$@\"\n", bin_dir().join("agent").display()),
    )
    .unwrap();
    let (own, wedge) = wedge_with_own_agent_script(&folder, 1.0);
    let plain = dir.join("plain.toml");
    std::fs::write(&plain, &wedge).unwrap();
    assert_ne!(std::env::current_dir().unwrap(), folder);
    let spawned = Run::spawn("own-relative").scenario(&own).run();
    let simulated = Run::simulate("own-relative-ref").scenario(&plain).run();
    assert!(
        spawned.file("trajectory.csv") == simulated.file("trajectory.csv"),
        "the relative command ran the built-in agent"
    );
    // The resolved scenario says where it ran, so that it runs alike from anywhere.
    let resolved = spawned.file("scenario.toml");
    assert!(
        resolved.contains(&format!("dir = \"{}\"", folder.display())),
        "{resolved}"
    );
}

#[test]
fn a_robots_own_agent_holds_none_of_the_orchestrators_bus_files() {
    // Robot 2's agent is a shell script that lists the files it was started with, then runs the
    // built-in agent. iceoryx2 opens its files without O_CLOEXEC, so without care it would
    // hold the orchestrator's share services of every robot of the run.
    let dir = scratch_dir("own-inherited-files").canonicalize().unwrap();
    let listing = dir.join("fds.txt");
    std::fs::write(
        dir.join("own-agent.sh"),
        format!(
            "ls -l /proc/$$/fd > '{}'\nexec '{}' \"$@\"\n",
            listing.display(),
            bin_dir().join("agent").display()
        ),
    )
    .unwrap();
    let (own, _) = wedge_with_own_agent_script(&dir, 0.2);
    let spawned = Run::spawn("own-inherited").scenario(&own).run();
    assert!(spawned.file("trajectory.csv").lines().count() > 200);
    let files = read(&listing);
    assert!(files.contains("0 ->"), "the listing: {files}");
    let bus: Vec<&str> = files.lines().filter(|l| l.contains("iox2_")).collect();
    assert!(bus.is_empty(), "inherited bus files: {bus:#?}");
}
