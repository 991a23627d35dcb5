"""A sweep of `orchestrator sweep EXPERIMENT.toml` run on a Ray cluster: one Ray task per run.

    python -m formation_agent.sweep EXPERIMENT.toml --ray ADDRESS [--out DIR]

What runs where:

1. here, `orchestrator sweep EXPERIMENT.toml --out DIR --plan` writes every run's
   `scenario.toml` and `DIR/plan.json` (the runs not finished yet, their runner and flags);
2. each unfinished run becomes a Ray task that writes its scenario into a scratch directory on
   its node, calls `orchestrator sweep-run` there (the node's own `orchestrator` binary, see
   `--node-orchestrator`), and returns the run's `run.json` and `summary.json` (and, with `--keep
   all`, every other file it wrote);
3. here, each returned run is written into `DIR/runs/NNNN/` as a local run would have left it;
4. here, `orchestrator sweep EXPERIMENT.toml --out DIR` finds every run finished and writes
   `results.csv`, `results.parquet` and the figures: the same code as a local sweep, so the
   table is the local sweep's row for row, and bit for bit in every metric (the wall times are
   each node's).

A sweep stopped (Ctrl-C, a lost driver) and started again skips the runs already written back,
as a local sweep does. Exit codes are the orchestrator's: 0, 1 when runs failed, 2 for a bad
experiment, 130 when interrupted.

The cluster: `ray start --head` on one machine and `ray start --address=HEAD:PORT` on the others
(Ray's token authentication is on by default: every node and this driver need the cluster's
token, `RAY_AUTH_TOKEN_PATH` or `~/.ray/auth_token`). Every node needs the `orchestrator` binary
of the same build: at the path `--node-orchestrator` gives (default: `orchestrator` on the node's
PATH), and this package (`pip install ./python[ray]`) in the Python Ray runs its tasks with.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

INTERRUPTED = 130


def _orchestrator_here(given: Optional[str]) -> str:
    """The local orchestrator: --orchestrator, else FORMATION_BIN_DIR's, else PATH's."""
    if given:
        return given
    bin_dir = os.environ.get("FORMATION_BIN_DIR")
    if bin_dir and (Path(bin_dir) / "orchestrator").exists():
        return str(Path(bin_dir) / "orchestrator")
    found = shutil.which("orchestrator")
    if not found:
        sys.exit(
            "formation_agent.sweep: no `orchestrator` on PATH; give --orchestrator PATH "
            "(cargo build --release puts it in target/release/)"
        )
    return found


def run_on_node(
    orchestrator: str, scenario_toml: str, runner: str, flags: list[str], keep_all: bool
) -> dict:
    """One run on the node this task landed on: returns its files (name -> bytes) and the
    orchestrator's exit code of `sweep-run` (0 once the run is recorded, whatever the run's own
    exit code, which is in run.json)."""
    with tempfile.TemporaryDirectory(prefix="formation-sweep-") as tmp:
        run_dir = Path(tmp)
        (run_dir / "scenario.toml").write_text(scenario_toml)
        done = subprocess.run(
            [orchestrator, "sweep-run", str(run_dir), "--runner", runner, "--", *flags],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        files: dict[str, bytes] = {}
        if done.returncode == 0:
            for p in sorted(run_dir.rglob("*")):
                name = p.relative_to(run_dir).as_posix()
                if p.is_file() and (keep_all or name in ("run.json", "summary.json")):
                    files[name] = p.read_bytes()
        return {
            "exit": done.returncode,
            "stderr": done.stderr[-2000:],
            "files": files,
            "node": os.uname().nodename,
        }


def _write_back(run_dir: Path, files: dict[str, bytes]) -> None:
    """Writes a run's files into its directory, run.json last (through a renamed file): a run is
    finished only once everything it needs is there."""
    for name, data in files.items():
        if name == "run.json":
            continue
        path = run_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    tmp = run_dir / ".run.json.tmp"
    tmp.write_bytes(files["run.json"])
    os.replace(tmp, run_dir / "run.json")


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m formation_agent.sweep",
        description="Run `orchestrator sweep EXPERIMENT.toml` on a Ray cluster, one task per run; "
        "the results table is the local sweep's.",
    )
    ap.add_argument("experiment", metavar="EXPERIMENT.toml")
    ap.add_argument(
        "--ray",
        metavar="ADDRESS",
        required=True,
        help="the cluster: HEAD:PORT as `ray start --head` printed it, `auto` (RAY_ADDRESS), "
        "or `local` (a cluster of this machine, started and stopped by this command)",
    )
    ap.add_argument("--out", metavar="DIR", help="output directory [default: sweeps/NAME]")
    ap.add_argument("--orchestrator", metavar="PATH", help="the orchestrator binary here")
    ap.add_argument(
        "--node-orchestrator",
        metavar="PATH",
        default="orchestrator",
        help="the orchestrator binary on every node [default: `orchestrator` on the node's PATH]",
    )
    ap.add_argument(
        "--keep",
        choices=["all", "summaries"],
        default="summaries",
        help="what comes back of each run: summaries (run.json, summary.json; default) or all "
        "its files",
    )
    ap.add_argument("--no-figures", action="store_true", help="draw no figures")
    args = ap.parse_args(argv)

    orchestrator = _orchestrator_here(args.orchestrator)
    experiment = Path(args.experiment)
    plan_cmd = [orchestrator, "sweep", str(experiment), "--plan"]
    if args.out:
        plan_cmd += ["--out", args.out]
    planned = subprocess.run(plan_cmd, stdout=subprocess.PIPE, text=True)
    if planned.returncode != 0:
        return planned.returncode
    # Its last line is `plan: DIR/plan.json` (DIR is the orchestrator's choice unless given).
    plan_file = Path(planned.stdout.strip().splitlines()[-1].removeprefix("plan: "))
    out = plan_file.parent
    plan = json.loads(plan_file.read_text())
    todo = [r for r in plan["runs"] if not r["finished"]]

    try:
        import ray
    except ImportError:
        print(
            "formation_agent.sweep: Ray is not installed: pip install 'formation-agent[ray]' "
            "(or pip install ray)",
            file=sys.stderr,
        )
        return 2

    interrupted = False
    if todo:
        if args.ray == "local":
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=args.ray, log_to_driver=False)
        remote = ray.remote(num_cpus=1)(run_on_node)
        pending = {}
        for r in todo:
            text = (out / r["dir"] / "scenario.toml").read_text()
            ref = remote.remote(
                args.node_orchestrator, text, r["runner"], plan["flags"], args.keep == "all"
            )
            pending[ref] = r
        total, done, failed = len(plan["runs"]), len(plan["runs"]) - len(todo), 0
        print(
            f"sweep {plan['name']}: {len(todo)} runs to make on Ray ({done} finished before), "
            f"into {out}",
            file=sys.stderr,
        )
        previous = signal.getsignal(signal.SIGINT)
        start = time.monotonic()
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    r = pending.pop(ref)
                    result = ray.get(ref)
                    if result["exit"] != 0:
                        # The run was not recorded (a signal on its node, a bad binary): it
                        # stays unfinished and a sweep started again makes it.
                        print(
                            f"run {r['run']} on {result['node']}: `orchestrator sweep-run` "
                            f"exited {result['exit']}: {result['stderr'].strip()}",
                            file=sys.stderr,
                        )
                        failed += 1
                        continue
                    _write_back(out / r["dir"], result["files"])
                    done += 1
                    if done % max(1, total // 10) == 0 or done == total:
                        print(
                            f"sweep: {done}/{total} runs, {time.monotonic() - start:.1f} s",
                            file=sys.stderr,
                        )
        except KeyboardInterrupt:
            interrupted = True
            for ref in pending:
                ray.cancel(ref, force=True)
        finally:
            signal.signal(signal.SIGINT, previous)
            ray.shutdown()
        if failed:
            print(
                f"formation_agent.sweep: {failed} runs were not recorded; run the sweep again "
                "to make them",
                file=sys.stderr,
            )
            return 1
    if interrupted:
        print(
            f"interrupted; `python -m formation_agent.sweep {experiment} --ray ... --out {out}` "
            "goes on from there",
            file=sys.stderr,
        )
        return INTERRUPTED
    table_cmd = [orchestrator, "sweep", str(experiment), "--out", str(out)]
    if args.no_figures:
        table_cmd.append("--no-figures")
    return subprocess.run(table_cmd).returncode


if __name__ == "__main__":
    sys.exit(main())
