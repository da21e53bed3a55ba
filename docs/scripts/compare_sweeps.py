#!/usr/bin/env python3
"""Compare the classes of two nonlinear sweeps point by point (the same axis values and repeat).

    python3 docs/scripts/compare_sweeps.py out/fig1c_converged_linear out/fig1c_verify_linear

Reads each DIR/points.csv, joins the rows whose axis values agree to 1e-9 and whose repeat is
the same (so the same noise seed), and prints how many agree, the disagreements, and a count
of each class in both. Only the standard library is used.
"""

import csv
import sys
from collections import Counter
from pathlib import Path

from phase_grid import FIXED  # the columns of points.csv that are not axes


def rows(directory):
    with open(Path(directory) / "points.csv", newline="") as f:
        reader = csv.DictReader(f)
        axes = [c for c in reader.fieldnames if c not in FIXED]
        return axes, list(reader)


def key(row, axes):
    return tuple(round(float(row[a]), 9) for a in axes) + (int(row.get("repeat", 0) or 0),)


def main(a_dir, b_dir):
    axes_a, a = rows(a_dir)
    axes_b, b = rows(b_dir)
    if axes_a != axes_b:
        sys.exit(f"the sweeps have different axes: {axes_a} and {axes_b}")
    by_key = {key(r, axes_a): r for r in a}
    pairs = [(by_key[key(r, axes_b)], r) for r in b if key(r, axes_b) in by_key]
    same = [p for p in pairs if p[0]["class"] == p[1]["class"]]
    print(f"{len(pairs)} common runs ({len(b)} in {b_dir}): {len(same)} agree "
          f"({100.0 * len(same) / max(len(pairs), 1):.1f} %)")
    print(f"classes in {a_dir} (common runs): {dict(Counter(p[0]['class'] for p in pairs))}")
    print(f"classes in {b_dir}: {dict(Counter(p[1]['class'] for p in pairs))}")
    for ra, rb in pairs:
        if ra["class"] != rb["class"]:
            where = ", ".join(f"{ax} = {ra[ax]}" for ax in axes_a)
            print(f"  {where}, repeat {ra.get('repeat', 0)}: {ra['class']} (t = {float(ra['t_final']):.4g}, "
                  f"n = {ra['n_reached']}) vs {rb['class']} (t = {float(rb['t_final']):.4g}, "
                  f"n = {rb['n_reached']})")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
