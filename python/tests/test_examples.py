"""The Python example, python/examples/slot-tracker: its own scenario file, run through `spawn`
as its README runs it, gives the Rust example's run (agents/examples/slot-tracker, the same law)
to rounding, and the law holds its slot."""

import os
import sys

import pytest

from cosim import Spawn
from support import BIN_DIR, REPO, read_csv

EXAMPLE = REPO / "python" / "examples" / "slot-tracker"


def path_with(*dirs: str) -> dict[str, str]:
    return {**os.environ, "PATH": os.pathsep.join([*dirs, os.environ.get("PATH", "")])}


def robot_rows(out, robot):
    return [r for r in read_csv(out / "trajectory.csv") if r["robot"] == str(robot)]


def test_the_python_slot_tracker_example_runs_its_wedge_as_the_rust_one(domain, tmp_path):
    # `python3` of the scenario's agent command is this interpreter, with the package.
    python = Spawn(
        domain,
        tmp_path / "python",
        "--scenario",
        str(EXAMPLE / "wedge.toml"),
        "--duration",
        "4",
        "--wait",
        "block",
        env=path_with(os.path.dirname(sys.executable)),
    )
    assert python.wait(python.deadline) == 0, python.output()
    mine = robot_rows(python.out, 2)
    assert len(mine) == 4001
    # It logs its slot error and holds its slot: under 2 cm from t = 2 s on (1.2 m at the start).
    assert all(r["e1"] != "" and r["e2"] != "" for r in mine)
    late = [float(r["e1"]) ** 2 + float(r["e2"]) ** 2 for r in mine if float(r["t"]) >= 2.0]
    assert max(late) ** 0.5 < 0.02
    # The same law in Rust (built by tests/run.sh beside the workspace's binaries).
    rust_agent = BIN_DIR / "slot-tracker"
    if not rust_agent.exists():
        pytest.skip(f"{rust_agent} is not built (tests/run.sh builds it)")
    scenario = (REPO / "agents" / "examples" / "slot-tracker" / "wedge.toml").read_text()
    (tmp_path / "rust.toml").write_text(scenario)
    rust = Spawn(
        domain,
        tmp_path / "rust",
        "--scenario",
        str(tmp_path / "rust.toml"),
        "--duration",
        "4",
        "--wait",
        "block",
        env=path_with(str(BIN_DIR)),
    )
    assert rust.wait(rust.deadline) == 0, rust.output()
    theirs = robot_rows(rust.out, 2)
    for a, b in zip(mine, theirs):
        for col in ("x", "y", "theta", "u_r", "u_l", "e1", "e2", "e3"):
            assert float(a[col]) == pytest.approx(float(b[col]), abs=1e-9), (a["tick"], col)
