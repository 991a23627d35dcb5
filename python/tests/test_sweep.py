"""`python -m formation_agent.sweep --ray`: the same sweep on a local Ray cluster (started by the
test on this machine with its own token, stopped afterwards) gives the local sweep's table, row
for row and bit for bit in every column but the wall time; the Parquet table holds the CSV's
values; nothing is left running."""

import csv
import math
import os
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from support import BIN_DIR, ORCHESTRATOR, need_binaries

EXPERIMENT = """
name = "ray-grid"
[base]
scenario = "wedge-s-curve"
[set]
duration = 0.5
[axes]
"link.delay_ticks" = [0, 3]
"follower_gains.k1" = [4.0, 6.0]
"link.seed" = { seeds = 3 }
[set.link]
drop_probability = 0.2
[metrics]
per_robot = true
"""

RAY_PROCESSES = ("gcs_server", "raylet", "ray::")


def ray_processes() -> list[str]:
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    return [l for l in out.splitlines() if any(p in l for p in RAY_PROCESSES)]


@pytest.fixture
def ray_cluster(tmp_path):
    """A one-node Ray cluster with token authentication, its token in tmp_path; yields its
    address and the environment that reaches it. `ray stop` afterwards (it stops this user's
    Ray processes of this machine), then nothing of Ray may be left."""
    pytest.importorskip("ray")
    need_binaries()
    ray_bin = Path(sys.executable).with_name("ray")
    ray_dir = tempfile.mkdtemp(prefix="ray-")
    token = tmp_path / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    # The node's tasks find `orchestrator` on their PATH (this machine's build), as the workers
    # inherit the environment `ray start` had.
    env = dict(
        os.environ,
        RAY_AUTH_TOKEN_PATH=str(token),
        RAY_USAGE_STATS_ENABLED="0",
        PATH=f"{BIN_DIR}{os.pathsep}{os.environ['PATH']}",
    )
    started = subprocess.run(
        [
            str(ray_bin),
            "start",
            "--head",
            "--port=0",
            "--node-ip-address=127.0.0.1",
            "--include-dashboard=false",
            "--disable-usage-stats",
            "--num-cpus=2",
            # Short: Ray's Unix sockets live under it (at most 107 bytes a path).
            f"--temp-dir={ray_dir}",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert started.returncode == 0, started.stdout + started.stderr
    found = re.search(r"ray start --address='([^']+)'", started.stdout + started.stderr)
    assert found, started.stdout + started.stderr
    try:
        yield found.group(1), env
    finally:
        subprocess.run([str(ray_bin), "stop", "--force"], env=env, capture_output=True, timeout=120)
        deadline = time.monotonic() + 60
        while ray_processes() and time.monotonic() < deadline:
            time.sleep(0.2)
        shutil.rmtree(ray_dir, ignore_errors=True)
        assert not ray_processes(), f"Ray left running: {ray_processes()}"


def read_table(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def without(header: list[str], rows: list[list[str]], column: str) -> list[list[str]]:
    i = header.index(column)
    return [r[:i] + r[i + 1 :] for r in rows]


def ray_sweep(experiment: Path, address: str, out: Path, env: dict, *extra: str):
    """`python -m formation_agent.sweep EXPERIMENT --ray ADDRESS --out OUT`, to its end."""
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "formation_agent.sweep",
            str(experiment),
            "--ray",
            address,
            "--out",
            str(out),
            "--orchestrator",
            str(ORCHESTRATOR),
            *extra,
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_a_sweep_on_a_local_ray_cluster_gives_the_local_sweeps_table(tmp_path, ray_cluster):
    address, env = ray_cluster
    experiment = tmp_path / "grid.toml"
    experiment.write_text(EXPERIMENT)
    local = tmp_path / "local"
    done = subprocess.run(
        [str(ORCHESTRATOR), "sweep", str(experiment), "--out", str(local), "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    on_ray = tmp_path / "ray-out"
    done = ray_sweep(experiment, address, on_ray, env)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "12 runs to make on Ray" in done.stderr, done.stderr

    header, rows = read_table(local / "results.csv")
    ray_header, ray_rows = read_table(on_ray / "results.csv")
    assert ray_header == header
    assert len(rows) == 12
    assert without(ray_header, ray_rows, "wall_time_s") == without(header, rows, "wall_time_s")
    assert all(r[header.index("exit_code")] == "0" for r in ray_rows)
    # Every run's summary is the local one, byte for byte.
    for i in range(12):
        name = f"runs/{i:04}/summary.json"
        assert (on_ray / name).read_bytes() == (local / name).read_bytes(), name

    # results.parquet holds the CSV's values, bit for bit.
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(on_ray / "results.parquet").to_pydict()
    assert list(table) == header
    for c, name in enumerate(header):
        for r, row in enumerate(ray_rows):
            want, got = row[c], table[name][r]
            if want == "":
                assert got is None, (name, r)
            elif isinstance(got, float):
                assert got == float(want) or (math.isnan(got) and want == "NaN"), (name, r)
            else:
                assert str(got) == want, (name, r, got, want)

    # Started again: nothing to make, the same table.
    again = ray_sweep(experiment, address, on_ray, env, "--no-figures")
    assert again.returncode == 0, again.stderr
    assert "to make on Ray" not in again.stderr
    assert without(*read_table(on_ray / "results.csv"), "wall_time_s") == without(
        header, rows, "wall_time_s"
    )
