"""Python groups: several robots in one Python process (a scenario's `[[groups]]`), per-robot
controllers or the numpy-vectorised follower law, against the Rust reference run; and the numpy
views of the frame they read.

The per-robot laws in a group give the Rust run bit for bit. The vectorised law computes every
operation of the per-robot port in its order, but numpy's `exp` (on CPUs with AVX-512, its own
SIMD code) may round an RBF unit an ulp away from libm's: its runs are compared within 1e-9
(scaled), and a unit test shows that with libm's `exp` swapped in the vectorised law is the
per-robot one bit for bit.
"""

import ctypes
import math
import random
import sys

import numpy as np
import pytest

from formation_agent import bus, follower_group, group
from formation_agent.actuator import ActuatorModel
from formation_agent.adaptation import AdaptiveVoltage
from formation_agent.controller import LeaderObservation, Observation, Own
from formation_agent.follower import FollowerLaw
from formation_agent.rbf import RbfLayer
from formation_agent.scenario import load

from cosim import Process, Spawn
from support import (
    ORCHESTRATOR,
    REPO,
    SCENARIOS,
    assert_same_output,
    compare_logs,
    processes_mentioning,
    read_csv,
    simulate,
    struct_bits,
)

DURATION = ("--duration", "2")


# ---- The numpy view of the frame ----


@pytest.mark.parametrize(
    "name, dt",
    [("RobotMeasurement", group.MEASUREMENT_DTYPE), ("Command", group.COMMAND_DTYPE)],
)
def test_the_numpy_dtypes_are_the_ctypes_layout_of_bus_py(name, dt):
    _, size, _, fields = bus.LAYOUT[name]
    cls = getattr(bus, name)
    assert dt.itemsize == size == ctypes.sizeof(cls)
    ours = [(f, dt.fields[f][1], dt.fields[f][0].itemsize) for f in dt.names]
    assert ours == [tuple(f) for f in fields], "names, offsets and sizes of bus.LAYOUT (Rust's)"
    for f, offset, _ in ours:
        assert getattr(cls, f).offset == offset, f


def test_a_frame_view_shares_the_samples_memory_without_copying():
    n = 5
    buf = (bus.RobotMeasurement * n)()
    buf[3].x_m, buf[3].active = 1.5, 1
    v = group.view(ctypes.addressof(buf), n, writeable=True)
    assert np.shares_memory(v, np.frombuffer(buf, dtype=np.uint8))
    assert v["x_m"][3] == 1.5 and v["active"][3] == 1
    v["theta_rad"][3] = -0.25  # through the view: the buffer changes
    assert buf[3].theta_rad == -0.25
    buf[4].v_mps = 2.0  # and the other way
    assert v["v_mps"][4] == 2.0


def test_a_frame_view_is_read_only_by_default():
    buf = (bus.RobotMeasurement * 2)()
    v = group.view(ctypes.addressof(buf), 2)
    with pytest.raises(ValueError, match="read-only"):
        v["x_m"][0] = 1.0


def test_the_groups_rows_are_a_view_when_consecutive_else_a_copy():
    buf = (bus.RobotMeasurement * 6)()
    whole = group.view(ctypes.addressof(buf), 6)
    consecutive = group.rows(whole, np.array([2, 3, 4]))
    assert np.shares_memory(consecutive, whole)
    buf[3].y_m = 7.0
    assert consecutive["y_m"][1] == 7.0
    scattered = group.rows(whole, np.array([1, 4]))
    assert not np.shares_memory(scattered, whole)
    assert scattered["y_m"].tolist() == [0.0, 0.0]


def test_a_group_output_is_checked_for_shape_naming_the_field():
    with pytest.raises(ValueError, match=r"u has shape \(3,\), not \(3, 2\)"):
        group.as_group_output(np.zeros(3), 3)
    out = group.as_group_output([[1, 2], [3, 4]], 2)
    assert out.u.dtype == np.float64 and out.e is None


# ---- The vectorised law against the per-robot port ----


def _laws(n, scenario, rng):
    """`n` followers of random slots, per robot and as one group."""
    g = scenario.follower_gains
    model, layer, h = ActuatorModel(scenario.body), RbfLayer(scenario.rbf), scenario.step
    sep = [rng.uniform(0.5, 3.0) for _ in range(n)]
    bear = [rng.uniform(-math.pi, math.pi) for _ in range(n)]
    d = scenario.body.front_offset
    singles = [
        FollowerLaw(g, sep[i], bear[i], d, h, AdaptiveVoltage(layer, g.rates(), model, h))
        for i in range(n)
    ]
    voltage = follower_group.AdaptiveVoltageGroup(n, layer, g.rates(), model, h)
    together = follower_group.FollowerGroupLaw(g, np.array(sep), np.array(bear), d, h, voltage)
    return singles, together


def _run_both(singles, together, rng, ticks):
    """Steps both on the same random observations; yields each tick's pair of outputs."""
    n = len(singles)
    for k in range(ticks):
        obs = [
            [rng.uniform(-3, 3), rng.uniform(-1, 3), rng.uniform(-2, 2), rng.uniform(0.2, 3)]
            + [rng.uniform(-math.pi, math.pi), rng.uniform(0, 3), rng.uniform(-2, 2)]
            + [rng.uniform(-3, 3)]
            for _ in range(n)
        ]
        a = np.array(obs)
        out = together.step(
            np.ones(n, dtype=bool), a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4],
            a[:, 5], a[:, 6], a[:, 7],
        )  # fmt: skip
        for i, s in enumerate(singles):
            o = obs[i]
            r = s.step(
                Observation(
                    tick=k,
                    t=k * 0.001,
                    robot=i + 1,
                    own=Own(0.0, 0.0, o[0], o[1], o[2]),
                    leader=LeaderObservation(
                        separation=o[3], bearing=o[4], v=o[5], w=o[6], theta=o[7]
                    ),
                )
            )
            got = [*out.u[i], *out.e[i], *out.vc[i], out.w1_norm[i], out.w2_norm[i], out.rho_hat[i]]
            want = [r.u_r, r.u_l, *r.e, *r.vc, r.w1_norm, r.w2_norm, r.rho_hat]
            yield got, want


def test_the_vectorised_law_with_libms_exp_is_the_per_robot_law_bit_for_bit(monkeypatch):
    monkeypatch.setattr(follower_group, "exp", np.frompyfunc(math.exp, 1, 1))
    scenario = load(str(SCENARIOS / "wedge-s-curve.toml"))
    rng = random.Random(22)
    singles, together = _laws(6, scenario, rng)
    for got, want in _run_both(singles, together, rng, 300):
        assert [struct_bits(x) for x in got] == [struct_bits(float(x)) for x in want], (got, want)


def test_the_vectorised_law_with_numpys_exp_is_the_per_robot_law_to_rounding():
    scenario = load(str(SCENARIOS / "wedge-s-curve.toml"))
    rng = random.Random(23)
    singles, together = _laws(6, scenario, rng)
    worst = 0.0
    for got, want in _run_both(singles, together, rng, 300):
        for x, y in zip(got, want):
            worst = max(worst, abs(x - y) / max(1.0, abs(y)))
    assert worst <= 1e-12, worst


# ---- Co-simulations ----


def _grouped(tmp_path, flags, groups):
    """The resolved scenario of `simulate FLAGS` with `groups` appended, as a file."""
    text = (simulate(tmp_path / "generated", *flags) / "scenario.toml").read_text()
    path = tmp_path / "grouped.toml"
    path.write_text(text + "\n" + groups)
    return path


def _group(robots, module):
    command = f'["{sys.executable}", "-m", "{module}"]'
    return f"[[groups]]\nrobots = {robots}\nagent = {{ command = {command} }}\n"


def _spawned(domain, tmp_path, path, wait="block"):
    spawn = Spawn(domain, tmp_path / "spawn", "--scenario", str(path), *DURATION, "--wait", wait)
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    assert processes_mentioning(spawn.sim) == [], "processes of the run still running"
    assert spawn.domain.shm_leftovers() == [], "iceoryx2 files left in /dev/shm"
    assert spawn.domain.record_leftovers() == [], "iceoryx2 service or node records left"
    return spawn


def _assert_within(out, reference, label):
    """trajectory.csv and adaptation.csv of `out` within 1e-9 (scaled) of the reference's; says
    how far and whether bit for bit."""
    for name in ("trajectory.csv", "adaptation.csv"):
        c = compare_logs(out / name, reference / name)
        how = (
            "bit for bit" if c.bit_identical() else f"first bit difference {c.first_bit_difference}"
        )
        print(f"{label}: {name}: {c.rows} rows, max scaled difference {c.max_scaled:.3g} ({how})")
        assert c.within(), f"{name}: scaled difference {c.max_scaled:.3g} at {c.worst}"


@pytest.mark.parametrize("wait", ["block", "spin"])
def test_the_wedge_in_one_python_process_of_per_robot_laws_gives_the_rust_run(
    domain, tmp_path, wait
):
    """`python -m formation_agent.paper` given `--robot 0 --robot 1 --robot 2`: three
    `Controller`s in one process, the leader's share handed to its followers in the process;
    every file of the Rust run, bit for bit, but the scenario that names the group."""
    flags = ("--scenario", "wedge-s-curve", *DURATION)
    path = _grouped(tmp_path, flags, _group([2, 0, 1], "formation_agent.paper"))
    spawn = _spawned(domain, tmp_path, path, wait)
    assert "3 robots in 1 agent process" in spawn.output(), spawn.output()
    assert_same_output(
        spawn.out, simulate(tmp_path / "ref", *flags), differ=("scenario.toml", "summary.json")
    )


def test_the_wedges_followers_in_one_vectorised_python_group_give_the_rust_run(domain, tmp_path):
    """scenarios/wedge-s-curve-python-group.toml: robots 1 and 2 in one
    `python -m formation_agent.paper_group` (numpy), robot 0 in Rust; within 1e-9 of the all-Rust
    wedge."""
    path = SCENARIOS / "wedge-s-curve-python-group.toml"
    text = path.read_text().replace('"python3"', f'"{sys.executable}"')
    ours = tmp_path / "wedge-s-curve-python-group.toml"
    ours.write_text(text)
    spawn = _spawned(domain, tmp_path, ours)
    assert "3 robots in 2 agent processes" in spawn.output(), spawn.output()
    reference = simulate(tmp_path / "ref", "--scenario", "wedge-s-curve", *DURATION)
    _assert_within(spawn.out, reference, "wedge, followers vectorised")


def test_a_tree_with_a_vectorised_python_group_of_leaders_and_followers_gives_the_rust_run(
    domain, tmp_path
):
    """A 7-robot tree: robots 1 to 6 in one vectorised Python group (robot 1 leads 3 and 4 inside
    it, robot 2 leads 5 and 6), robot 0 in Rust; and robot 0 in the same group in a second run
    (the leader law by itself beside the vectorised followers). Within 1e-9 of `simulate`."""
    flags = ("--scenario", "wedge-s-curve", "--robots", "7", "--formation", "tree", *DURATION)
    reference = simulate(tmp_path / "ref", *flags)
    for robots in ([1, 2, 3, 4, 5, 6], [0, 1, 2, 3, 4, 5, 6]):
        run = tmp_path / f"group-{len(robots)}"
        run.mkdir()
        path = _grouped(run, flags, _group(robots, "formation_agent.paper_group"))
        spawn = _spawned(domain, run, path)
        _assert_within(spawn.out, reference, f"tree, group {robots}")


@pytest.mark.parametrize("how, said", [("raise", "exited with code 1 at tick 57"), ("hang", "")])
def test_a_python_group_that_raises_or_hangs_is_reported_naming_its_robots(
    domain, tmp_path, how, said
):
    """A group's process under spawn's watch: the run exits 1 naming the process, every robot
    it ran, its pid and the tick; the agent's own message names the robot whose law raised."""
    flags = ("--scenario", "wedge-s-curve", *DURATION)
    script = REPO / "python/tests/agents/failing.py"
    groups = (
        f'[[groups]]\nrobots = [1, 2]\nagent = {{ command = ["{sys.executable}", "{script}"], '
        f'env = {{ FORMATION_FAIL = "{how}" }} }}\n'
    )
    path = _grouped(tmp_path, flags, groups)
    spawn = Spawn(
        domain, tmp_path / "spawn", "--scenario", str(path), *DURATION, "--wait", "block",
        tick_timeout=1.0,
    )  # fmt: skip
    assert spawn.wait(spawn.deadline) == 1, spawn.output()
    out = spawn.output()
    assert "the agent of robots 1, 2 (pid " in out, out
    if how == "raise":
        assert said in out, out
        assert (
            "robots 1, 2: error: robot 1: the controller (Failing) raised at tick 57: "
            "RuntimeError: deliberate failure of robot 1 (in step, failing.py:" in out
        ), out
    else:
        assert "sent no command for tick 57 within 1 s" in out, out
    assert processes_mentioning(spawn.sim) == [], "processes of the run still running"
    assert spawn.domain.shm_leftovers() == [], "iceoryx2 files left in /dev/shm"


def test_a_robot_removed_from_a_vectorised_python_group_leaves_the_others_as_they_were(
    domain, tmp_path
):
    """Robot 4 (a leaf of a 5-robot tree) removed from its vectorised group mid-run: the group's
    process runs robots 1 to 3 on, their rows (and robot 0's) as in the reference run, robot 4's
    row of the law masked out from its removal on."""
    flags = ("--scenario", "wedge-s-curve", "--robots", "5", "--formation", "tree")
    long = ("--duration", "4")
    path = _grouped(tmp_path, (*flags, *long), _group([1, 2, 3, 4], "formation_agent.paper_group"))
    spawn = Spawn(
        domain, tmp_path / "spawn", "--scenario", str(path), *long, "--realtime", "2",
        "--wait", "block",
    )  # fmt: skip
    spawn.wait_for_tick(300)
    remove = Process([str(ORCHESTRATOR), "remove", "--sim", spawn.sim, "--robot", "4"], domain.cwd)
    assert remove.wait(spawn.deadline) == 0, remove.output() + spawn.output()
    assert spawn.wait(spawn.deadline) == 0, spawn.output()
    assert "robot 4: left the simulation before tick" in spawn.output(), spawn.output()
    rows = read_csv(spawn.out / "trajectory.csv")
    reference = {
        (r["tick"], r["robot"]): r
        for r in read_csv(simulate(tmp_path / "ref", *flags, *long) / "trajectory.csv")
    }
    last = max(int(r["tick"]) for r in rows)
    assert sorted(int(r["robot"]) for r in rows if int(r["tick"]) == last) == [0, 1, 2, 3]
    for r in rows:
        want = reference[(r["tick"], r["robot"])]
        assert r == want, f"tick {r['tick']}, robot {r['robot']}: {r} vs {want}"
    assert processes_mentioning(spawn.sim) == [], "processes of the run still running"
