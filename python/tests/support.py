"""What the tests share: where the Rust binaries are, reading the run logs, comparing them, the
plant's sensing (to replay a logged run through the Python laws), an isolated iceoryx2 domain per
test, and running processes with deadlines."""

import csv
import ctypes
import ctypes.util
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import pytest

from formation_agent.angle import wrap

REPO = Path(__file__).resolve().parents[2]
"""The repository root (python/tests/ is two levels below it)."""
BIN_DIR = Path(os.environ.get("FORMATION_BIN_DIR", REPO / "target" / "release"))
"""Where `orchestrator`, `plant` and `agent` are (`FORMATION_BIN_DIR`, default target/release)."""
ORCHESTRATOR = BIN_DIR / "orchestrator"
SCENARIOS = REPO / "scenarios"

TOLERANCE = 1e-9
"""Largest scaled difference `|a - b| / max(1, |b|)` allowed between a Python and a Rust run."""


def need_binaries() -> None:
    """Skips the test, saying why, when the Rust binaries are not built."""
    missing = [b for b in ("orchestrator", "plant", "agent") if not (BIN_DIR / b).exists()]
    if missing:
        pytest.skip(
            f"{', '.join(missing)} not in {BIN_DIR}: build the workspace first "
            "(cargo build --release) or set FORMATION_BIN_DIR"
        )


# ---- Logs ----


def read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a run log, as text."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def cell(text: str) -> Optional[float]:
    """A log cell as a float (the logs use the shortest round-trip form); None when empty."""
    return None if text == "" else float(text)


@dataclass
class Comparison:
    """How two logs differ: rows, the largest scaled difference and where, the first cell whose
    bits differ."""

    rows: int
    max_scaled: float
    worst: str
    first_bit_difference: Optional[str]

    def within(self, tolerance: float = TOLERANCE) -> bool:
        return self.max_scaled <= tolerance

    def bit_identical(self) -> bool:
        return self.first_bit_difference is None


def compare_logs(ours: Path, reference: Path) -> Comparison:
    """Compares two logs of the same columns cell by cell; every row must be in both, in order."""
    a, b = read_csv(ours), read_csv(reference)
    assert len(a) == len(b), f"{ours} has {len(a)} rows, {reference} has {len(b)}"
    worst, where, first = 0.0, "", None
    for i, (ra, rb) in enumerate(zip(a, b, strict=True)):
        assert ra.keys() == rb.keys(), f"{ours}: columns {list(ra)} vs {list(rb)}"
        for col in ra:
            x, y = cell(ra[col]), cell(rb[col])
            label = (
                f"{ours.name} row {i + 1} (tick {rb.get('tick')}, robot {rb.get('robot')}) "
                f"column {col}: {ra[col]} vs {rb[col]}"
            )
            if (x is None) != (y is None):
                return Comparison(len(a), math.inf, label, label)
            if x is None:
                continue
            same_bits = struct_bits(x) == struct_bits(y)
            if not same_bits and first is None:
                first = label
            d = 0.0 if same_bits else abs(x - y) / max(1.0, abs(y))
            if math.isnan(d):
                d = math.inf
            if d > worst:
                worst, where = d, label
    return Comparison(len(a), worst, where, first)


RUNNER_OWN = ("plant.toml",)
"""Files of a run's output directory that say how one runner ran, not what the run was (only
`spawn` writes `plant.toml`, which names its bus): not compared. The same as the Rust tests'
`formation_tests::RUNNER_OWN`."""


NUMERIC_LOGS = ("trajectory.csv", "adaptation.csv", "link.csv")
"""The logs whose every cell is a number (`compare_logs` compares them)."""


def output_files(out: Path) -> set[str]:
    """The files of an output directory, relative to it, but `RUNNER_OWN`."""
    return {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()} - set(RUNNER_OWN)


def assert_same_output(out: Path, reference: Path, differ: tuple[str, ...] = ()) -> None:
    """`out` holds the files `reference` holds (but `RUNNER_OWN`), byte for byte, as the Rust
    tests' `formation_tests::assert_same_output` checks: the logs of numbers (`NUMERIC_LOGS`)
    are compared cell by cell first (within 1e-9 scaled, then bit for bit), so that a difference
    is named by row and column. `differ` are files that may differ on purpose (the `scenario.toml` of a run given
    another but equivalent scenario file); they must still be there."""
    files, theirs = output_files(reference), output_files(out)
    assert files == theirs, (
        f"{out} and {reference} hold other files: only in the reference "
        f"{sorted(files - theirs)}, only in {out} {sorted(theirs - files)}"
    )
    assert "trajectory.csv" in files, f"{reference} has no trajectory.csv: {sorted(files)}"
    for name in sorted(files - set(differ)):
        if name in NUMERIC_LOGS:
            c = compare_logs(out / name, reference / name)
            assert c.within(), f"{name}: scaled difference {c.max_scaled:.3g} at {c.worst}"
            assert c.bit_identical(), (
                f"{name}: within 1e-9 but not bit for bit, first at {c.first_bit_difference}"
            )
        a, b = (reference / name).read_bytes(), (out / name).read_bytes()
        if a != b:
            la, lb = a.splitlines(), b.splitlines()
            line = next(
                (i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb))
            )

            def shown(lines: list[bytes]) -> str:
                return repr(lines[line]) if line < len(lines) else "(the file ends before it)"

            raise AssertionError(
                f"{name} differs from the reference's, first at line {line + 1}:\n"
                f"  reference: {shown(la)}\n  this run:  {shown(lb)}"
            )


def struct_bits(x: float) -> int:
    """The bits of a float."""
    return ctypes.c_uint64.from_buffer(ctypes.c_double(x)).value


# ---- The plant's sensing, for replays ----

_libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
_libm.hypot.restype = ctypes.c_double
_libm.hypot.argtypes = (ctypes.c_double, ctypes.c_double)


def sensing(follower: dict[str, float], leader: dict[str, float], d: float) -> tuple[float, float]:
    """`(l_ij, psi_ij)` as `plant::LeaderSensing::between` computes them (libm's `hypot`, which
    Rust's `f64::hypot` calls; Python's `math.hypot` rounds differently)."""
    px = follower["x"] + math.cos(follower["theta"]) * d
    py = follower["y"] + math.sin(follower["theta"]) * d
    rel_x, rel_y = px - leader["x"], py - leader["y"]
    return _libm.hypot(rel_x, rel_y), wrap(math.atan2(rel_y, rel_x) - leader["theta"])


def ticks(rows: list[dict[str, str]]) -> dict[int, dict[int, dict[str, Optional[float]]]]:
    """Log rows by tick, then robot, as floats."""
    out: dict[int, dict[int, dict[str, Optional[float]]]] = {}
    for r in rows:
        out.setdefault(int(r["tick"]), {})[int(r["robot"])] = {k: cell(v) for k, v in r.items()}
    return out


# ---- Runs ----


def simulate(out: Path, *flags: str) -> Path:
    """`orchestrator simulate --out OUT FLAGS...`; returns OUT."""
    need_binaries()
    run = subprocess.run(
        [str(ORCHESTRATOR), "simulate", "--out", str(out), *flags],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, (
        f"simulate {' '.join(flags)} failed ({run.returncode}):\n{run.stderr}"
    )
    return out


class Domain:
    """An iceoryx2 domain of its own: processes started in `cwd` read `cwd/config/iceoryx2.toml`,
    whose prefix and root path no other run on the machine shares, so that what a test leaves in
    /dev/shm and in the root path is exactly its own."""

    def __init__(self) -> None:
        self.cwd = Path(tempfile.mkdtemp(prefix="fa"))
        self.prefix = f"fa{os.getpid()}x{self.cwd.name[2:]}_"
        self.root = self.cwd / "iox2"
        (self.cwd / "config").mkdir()
        (self.cwd / "config" / "iceoryx2.toml").write_text(
            f'[global]\nprefix = "{self.prefix}"\nroot-path = "{self.root}/"\n'
        )

    def shm_leftovers(self) -> list[str]:
        """This domain's files in /dev/shm, but the global management file every node keeps."""
        return sorted(
            n
            for n in os.listdir("/dev/shm")
            if n.startswith(self.prefix) and not n.endswith(".global_mgmt")
        )

    def record_leftovers(self) -> list[str]:
        """Service and node records left in the domain's root path."""
        left = []
        for kind in ("services", "nodes"):
            d = self.root / kind
            if d.is_dir():
                left += [f"{kind}/{p.relative_to(d)}" for p in d.rglob("*") if p.is_file()]
        return sorted(left)

    def remove(self) -> None:
        """Removes what is left of the domain (its global management file, its directories)."""
        for n in os.listdir("/dev/shm"):
            if n.startswith(self.prefix):
                try:
                    os.unlink(f"/dev/shm/{n}")
                except FileNotFoundError:
                    pass
        subprocess.run(["rm", "-rf", str(self.cwd)], check=False)


def processes_mentioning(text: str) -> list[str]:
    """Command lines of running processes that contain `text` (say, a unique `--sim` name)."""
    found = []
    me = os.getpid()
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == me:
            continue
        try:
            raw = Path(f"/proc/{pid}/cmdline").read_bytes()
            state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1][:1]
        except OSError:
            continue
        line = raw.replace(b"\0", b" ").decode(errors="replace")
        if text in line and state != "Z":
            found.append(f"{pid}: {line}")
    return found


def python_agent(args: list[str], module: str = "formation_agent.paper") -> list[str]:
    """The command line of a Python agent with `args` (the ones spawn prints)."""
    return [sys.executable, "-m", module, *args]


def printed_command(line: str) -> list[str]:
    """A command line spawn printed, program first."""
    return shlex.split(line)


def wait_for(proc: subprocess.Popen, deadline: float, what: str) -> int:
    """Waits for `proc` until the monotonic `deadline`; kills it and fails past it."""
    try:
        return proc.wait(timeout=max(0.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f"{what} did not end before its deadline")
