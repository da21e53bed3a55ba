#!/usr/bin/env python3
"""A sweep's majority classes as a Markdown table (rows: the first axis, columns: the second).

    python3 docs/scripts/phase_grid.py out/fig1c_converged_linear

Reads DIR/majority.csv (written by `stresslet sweep` when repeats > 1). Each cell is the
majority class's letter, with a `*` where the seeds disagree; a legend and the class counts
over every run (DIR/points.csv) follow. Only the standard library is used.
"""

import csv
import sys
from collections import Counter
from pathlib import Path

LETTER = {
    "stable": "s", "damped": "d", "segregation": "g", "growing_oscillation": "o",
    "contractile": "c", "travelling": "T", "swap": "W", "coexistence": "C", "blowup": "B",
    "failed": "F", "unresolved": "U", "modulated": "M", "stalled": "S",
}


SYMBOL = {"zeta_avg": "ζ_avg", "zeta_rel": "ζ_rel", "eta": "η", "k4": "k₄", "k3": "k₃"}


def symbol(key):
    leaf = key.rsplit(".", 1)[-1]
    return SYMBOL.get(leaf, leaf)


def main(directory):
    d = Path(directory)
    with open(d / "majority.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    axes = [k for k in rows[0] if k not in ("class", "agreement", "runs")]
    if len(axes) != 2:
        sys.exit(f"{directory}: a table needs two axes, the sweep has {axes}")
    ya, xa = axes
    xs = sorted({float(r[xa]) for r in rows})
    ys = sorted({float(r[ya]) for r in rows})
    cell = {}
    for r in rows:
        mark = "" if float(r["agreement"]) == 1.0 else "*"
        cell[(float(r[ya]), float(r[xa]))] = LETTER.get(r["class"], "?") + mark
    print(f"| {symbol(ya)} \\ {symbol(xa)} | " + " | ".join(f"{x:g}" for x in xs) + " |")
    print("|---" * (len(xs) + 1) + "|")
    for y in ys:
        print(f"| {y:g} | " + " | ".join(cell.get((y, x), "") for x in xs) + " |")
    with open(d / "points.csv", newline="") as f:
        runs = list(csv.DictReader(f))
    counts = Counter(r["class"] for r in runs)
    used = [c for c in LETTER if c in counts]
    print()
    print("Legend: " + ", ".join(f"{LETTER[c]} {c}" for c in used) + "; * the seeds disagree.")
    print(f"Runs: {len(runs)}; " + ", ".join(f"{c} {counts[c]}" for c in used) + ".")
    wall = sum(float(r["wall_seconds"]) for r in runs)
    print(f"CPU time of the runs: {wall:.0f} s.")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
