"""The table of docs/experiments.md's worked example, from a robustness sweep's results.csv:
for each value of AXIS, the median of METRIC with and without the network, the median over
friction draws of their ratio, and in how many draws the network's error is the smaller.

    python3 scenarios/experiments/paired.py sweeps/robustness-load/results.csv plant.load_change.mass
"""

import csv
import statistics
import sys

METRIC = "separation.rms_after_2s.mean"


def main(path: str, axis: str) -> None:
    rows = list(csv.DictReader(open(path, newline="")))
    print(f"| {axis} | with (median) | without (median) | with / without | draws where with is better |")
    print("|---|---|---|---|---|")
    for value in sorted({float(r[axis]) for r in rows}):
        runs = {
            nn: {r["friction_seed"]: float(r[METRIC]) for r in rows
                 if float(r[axis]) == value and r["control.neural_network"] == nn}
            for nn in ("true", "false")
        }
        seeds = sorted(runs["true"])
        on = [runs["true"][s] for s in seeds]
        off = [runs["false"][s] for s in seeds]
        ratio = statistics.median(a / b for a, b in zip(on, off))
        better = sum(a < b for a, b in zip(on, off))
        print(f"| {value:g} | {statistics.median(on):.2e} | {statistics.median(off):.2e} | "
              f"{ratio:.4f} | {better} of {len(seeds)} |")


if __name__ == "__main__":
    main(*sys.argv[1:3])
