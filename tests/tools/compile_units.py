#!/usr/bin/env python3
"""Counts the compile units (rustc runs) each of README's commands compiles on a fresh clone,
given what the commands before it built: the main command, the plant and agent of its first
run, tests/run.sh's builds, and docs/hosts.md's one-machine demo. Nothing is compiled: cargo's
unit graph (`--unit-graph`, unstable, unlocked with RUSTC_BOOTSTRAP=1) lists every unit with
its features and profile, and a unit counts as built once an earlier step planned it with the
same dependencies. "again" counts crates an earlier step compiled with other features.

    python3 tests/tools/compile_units.py            # this checkout
    python3 tests/tools/compile_units.py DIR FIRST_RUN DEMO
"""
import json, os, subprocess, sys, hashlib
root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
args = sys.argv[2:4] if len(sys.argv) >= 4 else ["build --release -p orchestrator -p plant-process -p agent-runtime",
                    "build --release -p orchestrator -p plant-process -p agent-runtime -p formation-hosts"]
steps = [
  ("main: cargo run -p orchestrator", ["build","--release","-p","orchestrator"], {}),
  ("main: first run builds plant+agent", args[0].split(), {}),
  ("tests: build --workspace --all-targets", ["build","--workspace","--release","--all-targets"], {}),
  ("tests: test --workspace", ["test","--workspace","--release","--no-run"], {}),
  ("tests: slot-tracker", ["build","--release","--manifest-path","agents/examples/slot-tracker/Cargo.toml"], {"CARGO_TARGET_DIR": root+"/target"}),
  ("hosts demo", args[1].split(), {}),
]
seen = set(); pkgs = set()
for name, args, env in steps:
    e = dict(os.environ, RUSTC_BOOTSTRAP="1", **env)
    out = subprocess.run(["cargo"]+args+["--unit-graph","-Z","unstable-options"], cwd=root, env=e, capture_output=True, text=True)
    if out.returncode: print(name, out.stderr[-500:]); continue
    units = json.loads(out.stdout)["units"]
    ids = [None]*len(units)
    def ident(i):
        if ids[i] is None:
            u = units[i]
            key = json.dumps([u["pkg_id"], u["target"]["name"], u["target"]["kind"], u["profile"], u["mode"], sorted(u["features"]), u["platform"], sorted(ident(d["index"]) for d in u["dependencies"])], sort_keys=True)
            ids[i] = hashlib.sha1(key.encode()).hexdigest()
        return ids[i]
    new = [i for i in range(len(units)) if ident(i) not in seen and units[i]["mode"] != "run-custom-build"]
    seen.update(ident(i) for i in range(len(units)))
    key = lambda i: (units[i]["pkg_id"], units[i]["target"]["name"], units[i]["mode"])
    again = sorted({units[i]["pkg_id"].split("#")[-1] for i in new if key(i) in pkgs})
    pkgs.update(key(i) for i in range(len(units)))
    print(f"{name}: {len(new)} units compiled, {len(again)} of them again: {' '.join(again[:40])}")
