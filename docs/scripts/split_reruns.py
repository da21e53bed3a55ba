"""Tabulates the reruns with time.turnover = "split" of the runs that stalled under explicit
turnover: per sweep row, the classes the split runs reach and how far both got.

    python3 docs/scripts/split_reruns.py EXPLICIT_DIR SPLIT_DIR [SPLIT_DIR ...]

EXPLICIT_DIR is the explicit sweep's directory (its points.csv); each SPLIT_DIR is the
directory of a sweep of configs/sweeps/fig1c_exponential_split/. Runs are matched by their
parameters and repeat (the seed is the scene's plus the repeat in both).
"""
import csv
import sys
from collections import Counter
from pathlib import Path


def rows(d):
    return list(csv.DictReader(open(Path(d) / "points.csv")))


def key(r, axes):
    return tuple(round(float(r[a]), 9) for a in axes) + (r["repeat"],)


explicit = rows(sys.argv[1])
print("| sweep | runs | explicit | split | explicit t reached | split t reached | split n reached |")
print("|---|---|---|---|---|---|---|")
for d in sys.argv[2:]:
    split = rows(d)
    if not split:
        continue
    fixed = {}
    spec = (Path(d) / "sweep.toml").read_text()
    for k in ("params.B",):
        for line in spec.splitlines():
            if line.startswith("set") and f'"{k}" =' in line:
                fixed[k] = float(line.split(f'"{k}" =')[1].split(",")[0].split("}")[0])
    axes = ["params.zeta_avg"]
    by_key = {}
    for r in explicit:
        if all(abs(float(r[k]) - v) < 1e-9 for k, v in fixed.items()):
            by_key[key(r, axes)] = r
    pairs = [(by_key.get(key(r, axes)), r) for r in split]
    pairs = [(e, s) for e, s in pairs if e is not None]
    ce = Counter(e["class"] for e, _ in pairs)
    cs = Counter(s["class"] for _, s in pairs)
    te = [float(e["t_final"]) for e, _ in pairs]
    ts = [float(s["t_final"]) for _, s in pairs]
    ns = sorted({s["n_reached"] for _, s in pairs})
    fmt = lambda c: ", ".join(f"{k} {v}" for k, v in sorted(c.items()))
    name = Path(d).name
    print(f"| {name} (B = {fixed.get('params.B', float('nan')):g}) | {len(pairs)} | {fmt(ce)} | {fmt(cs)} "
          f"| {min(te):.1f}–{max(te):.1f} | {min(ts):.1f}–{max(ts):.1f} | {', '.join(ns)} |")
