"""Times the 3-robot wedge with Rust and Python agents: all Rust, robot 2 in Python, all three in
Python, in each wait mode. The plant is started by this script (`spawn --external plant`) with
`--bench-out`, so every figure is the plant's own: per-tick latency (frame published to every
command held) over the timed ticks, their wall time, and the CPU time of the plant and all
agents. Also the wall time of the whole `spawn`, start-up included.

    target/python-venv/bin/python python/bench/bench.py [--repeat 3] [--duration 20]

Needs the release binaries (target/release, or FORMATION_BIN_DIR) and the package installed in
the Python that runs it. Prints a Markdown table; medians over the repeats. In block mode every
process runs on CPU 1 (as spawn places a small block-mode run on one core), else they spread.
"""

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("FORMATION_BIN_DIR", REPO / "target" / "release"))

CONFIGS = {
    "all Rust": (),
    "robot 2 Python": (2,),
    "all Python": (0, 1, 2),
}


def run_once(python_robots, wait: str, duration: float, warmup: int, sim: str, work: Path) -> dict:
    out = work / sim
    # As spawn places its own processes: block keeps them all on one core, the others spread.
    pin = ["taskset", "-c", "1"] if wait == "block" else []
    externals = ["--external", "plant"] + [a for r in python_robots for a in ("--external", str(r))]
    start = time.monotonic()
    spawn = subprocess.Popen(
        [
            *pin,
            str(BIN / "orchestrator"),
            "spawn",
            "--sim",
            sim,
            "--out",
            str(out),
            "--wait",
            wait,
            "--duration",
            str(duration),
            *externals,
        ],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    printed, pending = {}, None
    while len(printed) < 1 + len(python_robots):
        line = spawn.stdout.readline()
        if not line:
            raise SystemExit(f"spawn ended early:\n{spawn.stderr.read()}")
        line = line.strip()
        if pending is not None:
            printed[pending], pending = shlex.split(line), None
        elif line == "start the plant yourself:":
            pending = "plant"
        elif line.startswith("start robot "):
            pending = int(line.split()[2])
    report = work / f"{sim}.json"
    procs = [
        subprocess.Popen(
            [*pin, *printed["plant"], "--bench-out", str(report), "--warmup", str(warmup)], cwd=work
        )
    ]
    for r in python_robots:
        procs.append(
            subprocess.Popen(
                [*pin, sys.executable, "-m", "formation_agent.paper", *printed[r][1:]], cwd=work
            )
        )
    for p in procs:
        p.wait(timeout=600)
    spawn.communicate(timeout=600)
    wall = time.monotonic() - start
    b = json.loads(report.read_text())
    return {
        "spawn_s": wall,
        "p50_us": b["latency_ns"][0] / 1e3,
        "p99_us": b["latency_ns"][2] / 1e3,
        "per_tick_us": b["wall_s"] / b["ticks"] * 1e6,
        "cpu_per_tick_us": b["cpu_s"] / b["ticks"] * 1e6,
        "ticks": b["ticks"],
        "codes": [p.returncode for p in procs] + [spawn.returncode],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--waits", default="block,auto")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="fa-bench"))
    print(
        f"3-robot s-curve wedge, {args.duration} s = {round(args.duration / 0.001)} ticks, "
        f"{args.warmup} warm-up; medians of {args.repeat}; {os.cpu_count()} cores\n"
    )
    print(
        "| agents | wait | spawn wall s | tick p50 µs | tick p99 µs | wall/tick µs | CPU/tick µs |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    n = 0
    for wait in args.waits.split(","):
        for name, robots in CONFIGS.items():
            runs = []
            for _ in range(args.repeat):
                n += 1
                r = run_once(
                    robots, wait, args.duration, args.warmup, f"bench{os.getpid()}-{n}", work
                )
                assert all(c == 0 for c in r["codes"]), f"{name} {wait}: exit codes {r['codes']}"
                runs.append(r)
            med = {
                k: statistics.median(r[k] for r in runs)
                for k in ("spawn_s", "p50_us", "p99_us", "per_tick_us", "cpu_per_tick_us")
            }
            print(
                f"| {name} | {wait} | {med['spawn_s']:.2f} | {med['p50_us']:.1f} | "
                f"{med['p99_us']:.0f} | {med['per_tick_us']:.1f} | {med['cpu_per_tick_us']:.1f} |",
                flush=True,
            )
    subprocess.run(["rm", "-rf", str(work)], check=False)


if __name__ == "__main__":
    main()
