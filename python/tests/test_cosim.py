"""Python agents in a co-simulation, against the Rust reference run.

Each test runs `orchestrator spawn` with one or more robots left out (`--external`), starts
their agents in Python (the paper's laws, `formation_agent.paper`) with the command line spawn
prints, waits with a deadline, and compares the logs with `orchestrator simulate` of the same
scenario: every column of every tick within a scaled difference of 1e-9, and bit for bit.
"""

import json
import signal
import subprocess
import sys

import pytest

from cosim import Process, Spawn
from support import (
    BIN_DIR,
    ORCHESTRATOR,
    REPO,
    SCENARIOS,
    assert_same_output,
    processes_mentioning,
    read_csv,
    simulate,
)
from formation_agent import bus

SCENARIO = ("--scenario", "wedge-s-curve", "--duration", "2")


def assert_same_run(out, reference, same_scenario=True):
    """Every file of the reference run, byte for byte (`support.assert_same_output`, the files
    the Rust tests compare). A run given the Python scenario file (the wedge with robot 2's agent
    named) is compared with the all-Rust wedge: its `scenario.toml` names that agent, and its
    `summary.json` that scenario, which alone differ."""
    if same_scenario:
        assert_same_output(out, reference)
        return
    assert_same_output(out, reference, differ=("scenario.toml", "summary.json"))
    ours, theirs = (json.loads((d / "summary.json").read_text()) for d in (out, reference))
    assert ours.pop("scenario") == "wedge-s-curve-python", ours
    theirs.pop("scenario")
    assert ours == theirs, "summary.json differs from the reference's beyond the scenario's name"


def assert_nothing_left(spawn: Spawn):
    assert processes_mentioning(spawn.sim) == [], "processes of the run still running"
    assert spawn.domain.shm_leftovers() == [], "iceoryx2 files left in /dev/shm"
    assert spawn.domain.record_leftovers() == [], "iceoryx2 service or node records left"


def run_with_python(domain, tmp_path, robots, flags=SCENARIO, wait="block"):
    spawn = Spawn(
        domain, tmp_path / "spawn", *flags, "--wait", wait, externals=tuple(str(r) for r in robots)
    )
    agents = {r: spawn.start_python(str(r)) for r in robots}
    for r, a in agents.items():
        assert a.wait(spawn.deadline) == 0, (
            f"robot {r}'s Python agent failed:\n{a.output()}\n{spawn.output()}"
        )
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    return spawn


@pytest.mark.parametrize("wait", ["block", "spin", "auto"])
def test_robot_2_in_python_gives_the_rust_run(domain, tmp_path, wait):
    spawn = run_with_python(domain, tmp_path, [2], wait=wait)
    if wait == "auto":
        printed = spawn.commands["2"]
        assert printed[printed.index("--wait") + 1].startswith("spin-nap:"), printed
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *SCENARIO))
    assert_nothing_left(spawn)


def test_all_three_robots_in_python_give_the_rust_run(domain, tmp_path):
    spawn = run_with_python(domain, tmp_path, [0, 1, 2])
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *SCENARIO))
    assert_nothing_left(spawn)


def test_the_python_scenario_is_the_paper_wedge_with_robot_2_in_python(domain, tmp_path):
    flags = ("--scenario", str(SCENARIOS / "wedge-s-curve-python.toml"), "--duration", "2")
    spawn = run_with_python(domain, tmp_path, [2], flags=flags)
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *SCENARIO), same_scenario=False)
    assert_nothing_left(spawn)


def test_a_python_follower_hears_a_lossy_link_as_the_rust_one(domain, tmp_path):
    flags = (*SCENARIO, "--link-delay", "3", "--link-drop", "0.2", "--seed", "7")
    spawn = run_with_python(domain, tmp_path, [1, 2], flags=flags)
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *flags))
    assert (spawn.out / "link.csv").exists(), "a lossy link is logged"
    assert_nothing_left(spawn)


def test_a_python_controller_that_raises_is_reported_with_robot_and_tick(domain, tmp_path):
    spawn = Spawn(
        domain, tmp_path / "spawn", *SCENARIO, "--wait", "block", externals=("2",), tick_timeout=1.0
    )
    agent = spawn.start_python(
        "2", script=REPO / "python/tests/agents/raising.py", env={"FORMATION_RAISE_AT": "57"}
    )
    assert agent.wait(spawn.deadline) == 1, agent.output()
    stderr = "".join(agent.stderr)
    assert (
        "robot 2: error: the controller (Raising) raised at tick 57: RuntimeError: "
        "deliberate failure of robot 2 (in step, raising.py:" in stderr
    ), stderr
    assert "Traceback" in stderr, "the traceback is shown"
    assert "runtime.py" not in stderr, "the traceback is the controller's, not the runtime's"
    assert spawn.wait(spawn.deadline) == 1, spawn.output()
    assert "robot 2 (pid external) sent no command for tick 57" in spawn.output(), spawn.output()
    assert_nothing_left(spawn)


def test_sigterm_ends_a_python_agent_with_0(domain, tmp_path):
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        "--scenario",
        "wedge-s-curve",
        "--duration",
        "20",
        "--realtime",
        "1",
        externals=("2",),
        tick_timeout=1.0,
    )
    agent = spawn.start_python("2")
    spawn.wait_for_tick(500)  # into the paced run: the agent has answered 500 ticks
    assert agent.proc.poll() is None, agent.output()
    agent.signal(signal.SIGTERM)
    assert agent.wait(spawn.deadline) == 0, agent.output()
    assert spawn.wait(spawn.deadline) == 1, spawn.output()
    assert "robot 2 (pid external) sent no command" in spawn.output(), spawn.output()
    assert_nothing_left(spawn)


def test_a_second_python_agent_of_a_robot_is_refused_and_the_run_goes_on(domain, tmp_path):
    """A frame names who answers for each robot (`owner_pid`): a second Python agent of robot 2,
    started by hand into the running simulation, is a stray; it exits 3 naming the pid that
    answers, as the Rust agent does (tests/tests/integration/strays.rs), and the run's bytes are
    the Rust run's."""
    flags = ("--scenario", "wedge-s-curve", "--duration", "4", "--realtime", "1")
    spawn = Spawn(domain, tmp_path / "spawn", *flags, externals=("2",), tick_timeout=1.0)
    agent = spawn.start_python("2")
    spawn.wait_for_tick(500)
    stray = spawn.start_python("2")
    assert stray.wait(spawn.deadline) == int(bus.AgentExit.REFUSED), stray.output()
    said = (
        f"robot 2: error: simulation `{spawn.sim}` already has an agent for robot 2: pid "
        f"{agent.pid} answers for it (its hello came first); this one sent nothing and exits"
    )
    assert said in stray.output(), stray.output()
    assert agent.wait(spawn.deadline) == 0, agent.output()
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *flags[:4]))
    assert_nothing_left(spawn)


def test_a_python_agent_ends_with_1_when_the_plant_is_gone(domain, tmp_path):
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        "--scenario",
        "wedge-s-curve",
        "--duration",
        "20",
        "--realtime",
        "1",
        externals=("plant", "2"),
        tick_timeout=1.0,
    )
    plant = spawn.start_plant()
    agent = spawn.start_python("2")
    spawn.wait_for_tick(500)  # into the paced run: the plant and the agent are running
    assert agent.proc.poll() is None, agent.output()
    plant.kill()
    assert agent.wait(spawn.deadline) == 1, agent.output()
    assert "robot 2: error: the plant is gone" in "".join(agent.stderr), agent.output()
    spawn.signal(signal.SIGTERM)
    spawn.wait(spawn.deadline)
    assert processes_mentioning(spawn.sim) == []


def python_bin_dir(tmp_path, only_robot=None, script=None):
    """A `--bin-dir` whose `agent` is the Python paper agent (or `script`), for every robot or
    only for `only_robot` (the others get the Rust agent), and whose `plant` is the real one:
    spawn then starts Python agents, joiners included, under its watch, as a scenario's
    per-robot agent command will."""
    d = tmp_path / "bin"
    d.mkdir()
    (d / "plant").symlink_to(BIN_DIR / "plant")
    agent = d / "agent"
    python = (
        f'"{sys.executable}" "{script}"'
        if script
        else f'"{sys.executable}" -m formation_agent.paper'
    )
    if only_robot is None:
        agent.write_text(f'#!/bin/sh\nexec {python} "$@"\n')
    else:
        agent.write_text(
            f'#!/bin/sh\ncase " $* " in *" --robot {only_robot} "*) exec {python} "$@";; esac\n'
            f'exec "{BIN_DIR / "agent"}" "$@"\n'
        )
    agent.chmod(0o755)
    return d


def test_python_agents_join_leave_and_follow_a_new_leader(domain, tmp_path):
    """Robot 3 joins behind robot 2 (a Python agent started with --leader, --separation,
    --bearing-deg), then robot 2 leaves with --reassign: robot 3 must switch to robot 0's share
    one tick ahead (next_leader), or the run would stall on the tick timeout."""
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        "--scenario",
        "wedge-s-curve",
        "--duration",
        "8",
        "--realtime",
        "2",
        "--wait",
        "block",
        bin_dir=python_bin_dir(tmp_path),
    )
    # The run is going (its services are there for add-follower): it has logged a tick.
    spawn.wait_for_tick(1)
    join = Process(
        [
            str(ORCHESTRATOR),
            "add-follower",
            "--sim",
            spawn.sim,
            "--leader",
            "2",
            "--separation",
            "2",
            "--bearing",
            "180",
        ],
        domain.cwd,
    )
    assert join.wait(spawn.deadline) == 0, join.output() + spawn.output()
    assert "3" in "".join(join.stdout), join.output()
    remove = Process(
        [str(ORCHESTRATOR), "remove", "--sim", spawn.sim, "--robot", "2", "--reassign"], domain.cwd
    )
    assert remove.wait(spawn.deadline) == 0, remove.output() + spawn.output()
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    rows = read_csv(spawn.out / "trajectory.csv")
    last = int(rows[-1]["tick"])
    robots_at_end = sorted(int(r["robot"]) for r in rows if int(r["tick"]) == last)
    assert robots_at_end == [0, 1, 3], f"robots at the last tick {last}: {robots_at_end}"
    assert_nothing_left(spawn)


def test_a_python_controller_that_raises_under_the_orchestrators_watch_is_reported(
    domain, tmp_path
):
    """What the scenario's `agent` command will give: spawn starts the Python agent itself, sees
    it exit 1 and names robot and tick."""
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        *SCENARIO,
        "--wait",
        "block",
        bin_dir=python_bin_dir(
            tmp_path, only_robot=2, script=REPO / "python/tests/agents/raising.py"
        ),
    )
    assert spawn.wait(spawn.deadline) == 1, spawn.output()
    out = spawn.output()
    assert "robot 2 (pid" in out and "at tick 57" in out, out
    assert "robot 2: error: the controller (Raising) raised at tick 57: RuntimeError" in out, out
    assert_nothing_left(spawn)


def venv_path() -> dict[str, str]:
    """The environment with this interpreter's bin/ first on PATH, as an activated virtual
    environment has it: `python3` in an agent command is then this one, with the package."""
    import os

    bindir = os.path.dirname(sys.executable)
    return {**os.environ, "PATH": bindir + os.pathsep + os.environ.get("PATH", "")}


def test_the_python_scenario_runs_its_agent_command_and_gives_the_rust_run(domain, tmp_path):
    """spawn starts robot 2's `agent = { command = [...] }` itself (through PATH) and the run is
    the all-Rust wedge-s-curve, bit for bit."""
    flags = ("--scenario", str(SCENARIOS / "wedge-s-curve-python.toml"), "--duration", "2")
    spawn = Spawn(domain, tmp_path / "spawn", *flags, "--wait", "block", env=venv_path())
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *SCENARIO), same_scenario=False)
    assert_nothing_left(spawn)


def test_a_python_follower_joins_with_add_follower_command_and_converges(domain, tmp_path):
    """A Python follower added at run time with `add-follower --command` takes its place like a
    Rust one: its separation error falls below 1 cm within 3 s of its join."""
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        "--scenario",
        "wedge-s-curve",
        "--duration",
        "8",
        "--realtime",
        "2",
        "--wait",
        "block",
        env=venv_path(),
    )
    # The run is going (its services are there for add-follower): it has logged a tick.
    spawn.wait_for_tick(1)
    join = Process(
        [
            str(ORCHESTRATOR),
            "add-follower",
            "--sim",
            spawn.sim,
            "--leader",
            "2",
            "--bearing",
            "-120",
            "--command",
            f"{sys.executable} -m formation_agent.paper",
        ],
        domain.cwd,
    )
    assert join.wait(spawn.deadline) == 0, join.output() + spawn.output()
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    rows = read_csv(spawn.out / "trajectory.csv")
    joiner = [r for r in rows if r["robot"] == "3"]
    assert joiner, "robot 3 is logged"
    t0 = float(joiner[0]["t"])
    settled = next((float(r["t"]) for r in joiner if abs(float(r["sep_err"])) < 0.01), None)
    assert settled is not None and settled - t0 < 3.0, f"joined at {t0} s, settled at {settled}"
    assert_nothing_left(spawn)


@pytest.mark.parametrize(
    "how, said",
    [
        ("raise", "exited with code 1 at tick 57"),
        ("bad-output", "exited with code 1 at tick 57"),
        ("exit", "exited with code 3 at tick 57"),
        ("hang", "sent no command for tick 57 within 1 s"),
    ],
)
def test_a_python_agent_that_raises_exits_or_hangs_is_reported_like_a_rust_one(
    domain, tmp_path, how, said
):
    """Robot 2 named by the scenario's `agent` command, under spawn's watch: the run exits 1
    naming robot, pid and tick, and nothing is left running or on the bus."""
    scenario = (SCENARIOS / "wedge-s-curve.toml").read_text()
    robot2 = "friction = { mu1 = 0.9, mu2 = 0.8, mu3 = 0.2, mu4 = 0.6 }"
    assert robot2 in scenario
    script = REPO / "python/tests/agents/failing.py"
    scenario = scenario.replace(
        robot2,
        f'{robot2}\nagent = {{ command = ["{sys.executable}", "{script}"], '
        f'env = {{ FORMATION_FAIL = "{how}" }} }}',
    )
    path = tmp_path / "failing.toml"
    path.write_text(scenario)
    spawn = Spawn(
        domain,
        tmp_path / "spawn",
        "--scenario",
        str(path),
        "--duration",
        "2",
        "--wait",
        "block",
        tick_timeout=1.0,
    )
    assert spawn.wait(spawn.deadline) == 1, spawn.output()
    out = spawn.output()
    assert "robot 2 (pid " in out and said in out, out
    if how == "raise":
        assert (
            "robot 2: error: the controller (Failing) raised at tick 57: RuntimeError: "
            "deliberate failure of robot 2 (in step, failing.py:" in out
        ), out
    if how == "bad-output":
        assert (
            "robot 2: error: the controller's (Failing) output at tick 57 is not a number: "
            "u_r = 'x' (TypeError: must be real number, not str)" in out
        ), out
        assert "on the bus" not in out, out
    assert_nothing_left(spawn)


TRAIL = ("--duration", "2", "--robots", "4", "--formation", "column", "--law", "trail")


def test_a_python_root_shares_the_reference_a_trail_column_follows(domain, tmp_path):
    """Robot 0 in Python (the paper's leader law) puts its reference sample in its share; the
    Rust trail followers behind it relay it and follow it as in the all-Rust run, bit for bit."""
    flags = ("--scenario", "wedge-s-curve", *TRAIL)
    spawn = run_with_python(domain, tmp_path, [0], flags=flags)
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *flags))
    assert_nothing_left(spawn)


def test_a_python_follower_relays_the_reference_to_the_trail_followers_behind_it(
    domain, tmp_path
):
    """Robot 1 in Python runs the paper's follower law in a trail column: it relays the root's
    reference sample in its share, one hop per tick, as the Rust agent does, so robots 2 and 3
    (trail) move as in the all-Rust run, bit for bit."""
    generated = simulate(tmp_path / "gen", "--scenario", "wedge-s-curve", *TRAIL)
    text = (generated / "scenario.toml").read_text()
    assert text.count('controller = "trail"') == 3, text
    mixed = tmp_path / "mixed.toml"
    mixed.write_text(text.replace('controller = "trail"', 'controller = "paper"', 1))
    flags = ("--scenario", str(mixed), "--duration", "2")
    spawn = run_with_python(domain, tmp_path, [1], flags=flags)
    assert_same_run(spawn.out, simulate(tmp_path / "ref", *flags))
    assert_nothing_left(spawn)


def test_a_python_agent_on_another_host_gives_the_rust_run(domain, tmp_path):
    """Robot 2's Python agent runs under a `formation-host serve` daemon, "host B", paired with
    this orchestrator and reached over mutual TLS on loopback (docs/hosts.md):
    the scenario's robot asks B for its declared program `paper-py` (`agent = { program =
    "paper-py" }`), the same program as a local Python agent, and the run is the all-Rust
    wedge-s-curve bit for bit, with nothing left on either side."""
    import socket

    host_bin = BIN_DIR / "formation-host"
    if not host_bin.exists():
        pytest.fail(f"{host_bin} is missing: cargo build --release -p formation-hosts")
    pairings = tmp_path / "pairings"
    paired = subprocess.run(
        [str(host_bin), "pair", "--host", "B", "--pairings", str(pairings)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert paired.returncode == 0, paired.stderr
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tls/127.0.0.1:{s.getsockname()[1]}"
    env = {**venv_path(), "FORMATION_PAIRINGS": str(pairings)}
    # The daemon declares `paper-py` and finds its `python3` through its PATH: the venv.
    daemon = Process(
        [
            str(host_bin),
            "serve",
            "--name",
            "B",
            "--listen",
            endpoint,
            "--agent",
            "paper-py=python3 -m formation_agent.paper",
        ],
        domain.cwd,
        env,
    )
    try:
        flags = (
            "--scenario",
            str(SCENARIOS / "wedge-s-curve-python.toml"),
            "--duration",
            "2",
            "--remote",
            "2@B",
            "--zenoh-connect",
            endpoint,
        )
        spawn = Spawn(domain, tmp_path / "spawn", *flags, env=env)
        assert spawn.wait(spawn.deadline) == 0, spawn.output() + daemon.output()
        assert "on host B" in spawn.output(), spawn.output()
        assert_same_run(spawn.out, simulate(tmp_path / "ref", *SCENARIO), same_scenario=False)
    finally:
        daemon.stop()
    assert daemon.proc.returncode == 0, daemon.output()
    assert "programs: builtin, paper-py" in daemon.output(), daemon.output()
    assert_nothing_left(spawn)
