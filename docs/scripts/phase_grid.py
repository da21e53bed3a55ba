#!/usr/bin/env python3
"""A sweep's majority classes as a Markdown table (rows: the first axis, columns: the second).

    python3 docs/scripts/phase_grid.py out/fig1c_converged_linear

Reads DIR/majority.csv (written by `stresslet sweep` when repeats > 1), or computes it from
the runs DIR/points.csv holds so far (a sweep still running, or interrupted). Each cell is the
majority class's letter, with a `*` where the seeds disagree (or, unfinished, `(2)` where only
two of the repeats are there); a legend and the class counts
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


# the engine's order of classes (a tie goes to the one listed first), as in Class::ALL
ORDER = ["stable", "damped", "segregation", "growing_oscillation", "contractile", "travelling",
         "swap", "coexistence", "blowup", "failed", "unresolved", "modulated", "stalled"]

FIXED = {"id", "repeat", "class", "amplitude", "growth", "mode", "omega", "speed", "period",
         "t_final", "n_reached", "sideband_ratio", "modulation_frequency", "status",
         "wall_seconds"}


def majority(d):
    """DIR/majority.csv, or (a sweep still running or interrupted) the same table computed
    from the runs DIR/points.csv holds so far."""
    if (d / "majority.csv").exists():
        with open(d / "majority.csv", newline="") as f:
            return list(csv.DictReader(f))
    with open(d / "points.csv", newline="") as f:
        runs = list(csv.DictReader(f))
    axes = [k for k in runs[0] if k not in FIXED]
    by_point = {}
    for r in runs:
        by_point.setdefault(tuple(r[a] for a in axes), []).append(r["class"])
    out = []
    for point, classes in by_point.items():
        counts = Counter(classes)
        best = max(counts, key=lambda c: (counts[c], -ORDER.index(c) if c in ORDER else -99))
        row = dict(zip(axes, point))
        row.update({"class": best, "agreement": f"{counts[best] / len(classes):.4f}",
                    "runs": str(len(classes))})
        out.append(row)
    return out


SYMBOL = {"zeta_avg": "ζ_avg", "zeta_rel": "ζ_rel", "eta": "η", "k4": "k₄", "k3": "k₃"}


def symbol(key):
    leaf = key.rsplit(".", 1)[-1]
    return SYMBOL.get(leaf, leaf)


def main(directory):
    d = Path(directory)
    rows = majority(d)
    axes = [k for k in rows[0] if k not in ("class", "agreement", "runs")]
    if len(axes) != 2:
        sys.exit(f"{directory}: a table needs two axes, the sweep has {axes}")
    ya, xa = axes
    xs = sorted({float(r[xa]) for r in rows})
    ys = sorted({float(r[ya]) for r in rows})
    cell = {}
    for r in rows:
        mark = "" if float(r["agreement"]) == 1.0 else "*"
        if "runs" in r and 0 < int(r["runs"]) < max(int(q["runs"]) for q in rows):
            mark += f" ({r['runs']})"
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
