#!/usr/bin/env bash
# Do two builds of stresslet compute the same thing? Runs a set of scenes (1D periodic and
# walls, adaptive and fixed grids, the split turnover, finite volumes, 2D on one and on two
# threads, a sweep) with both binaries and compares every dataset of every run.h5 (the run id
# aside) bit for bit, and a sweep's points.csv value for value (wall times aside). A performance change that
# keeps the arithmetic must pass with --exact; one that reorders floating-point sums must pass
# within 1e-12 relative (the default check, which also prints the largest difference).
#
#   docs/scripts/same_results.sh OLD_BIN NEW_BIN [--exact]
#
# Needs h5py (PYTHON=/path/to/python with h5py installed; default python3).
set -euo pipefail
old=${1:?old stresslet binary}
new=${2:?new stresslet binary}
exact=${3:-}
py=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cases=(
  "s1_modes|--set domain.n=256 --set time.t_end=3"
  "s1_modes|--set domain.n=128 --set domain.adaptive=true --set domain.n_max=512 --set time.t_end=4.2"
  "s1_modes|--set params.eta=0.0 --set domain.n=128 --set time.t_end=3"
  "s8|--set time.t_end=5"
  "s4|--set time.t_end=5"
  "swap|--set domain.n=128 --set time.t_end=40"
  "swap_exponential|--set domain.n=128 --set time.t_end=20 --set time.turnover=\"split\""
  "s1|--set space.method=\"fv\" --set domain.n=256 --set time.t_end=2"
  "chains_2d|--set domain.nx=64 --set domain.ny=64 --set time.t_end=1.5"
  "punctum_2d|--set domain.nx=64 --set domain.ny=64 --set time.t_end=0.5"
  "cell_anchors_2d|--set domain.nx=64 --set domain.ny=64 --set time.t_end=0.5"
)
i=0
for c in "${cases[@]}"; do
  scene=${c%%|*}
  args=${c#*|}
  for threads in 1 2; do
    for which in old new; do
      bin=$old
      [ "$which" = new ] && bin=$new
      # shellcheck disable=SC2086
      RAYON_NUM_THREADS=$threads "$bin" run "$scene" $args --out "$work/$i/$which$threads" \
        > "$work/$i.$which$threads.log" 2>&1 || true
    done
  done
  echo "$i $scene $args" >> "$work/cases"
  i=$((i + 1))
done

# a small sweep (the rayon scheduler over points; points are serial inside)
cat > "$work/sweep.toml" <<'EOF'
description = "same_results: a small nonlinear sweep"
scene = "swap"
kind = "nonlinear"
repeats = 2
set = { "domain.n" = 64, "time.t_end" = 30.0 }
[[axis]]
key = "params.zeta_avg"
linspace = [3.0, 3.8, 3]
EOF
for which in old new; do
  bin=$old
  [ "$which" = new ] && bin=$new
  "$bin" sweep "$work/sweep.toml" --out "$work/sweep_$which" --threads 2 > "$work/sweep_$which.log" 2>&1 || true
done

"$py" - "$work" "$exact" <<'EOF'
import csv, os, sys
import h5py, numpy as np
work, exact = sys.argv[1], sys.argv[2] == "--exact"
bad, worst = 0, 0.0
def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name != "run_id":
                out[name] = obj[()]
        f.visititems(visit)
    return out
for line in open(os.path.join(work, "cases")):
    i, desc = line.split(" ", 1)
    ref = os.path.join(work, i, "old1", "run.h5")
    for tag in ["old2", "new1", "new2"]:
        other = os.path.join(work, i, tag, "run.h5")
        if not (os.path.exists(ref) and os.path.exists(other)):
            print(f"MISSING  case {i} ({desc.strip()}) {tag}")
            bad += 1
            continue
        a, b = datasets(ref), datasets(other)
        if a.keys() != b.keys():
            print(f"DIFFER   case {i} {tag}: datasets {sorted(a.keys() ^ b.keys())}")
            bad += 1
            continue
        for k in a:
            x, y = np.asarray(a[k]), np.asarray(b[k])
            if x.shape != y.shape:
                print(f"DIFFER   case {i} {tag} {k}: shapes {x.shape} {y.shape}")
                bad += 1
            elif x.dtype.kind == "f":
                same = np.array_equal(x.view(np.uint64), y.view(np.uint64)) if x.dtype == np.float64 else np.array_equal(x, y)
                if not same:
                    scale = np.maximum(np.abs(x), 1e-300)
                    rel = float(np.nanmax(np.abs(x - y) / scale)) if x.size else 0.0
                    worst = max(worst, rel)
                    if exact or rel > 1e-12:
                        print(f"DIFFER   case {i} {tag} {k}: largest relative difference {rel:.3e}")
                        bad += 1
            elif not np.array_equal(x, y):
                print(f"DIFFER   case {i} {tag} {k}")
                bad += 1
    print(f"checked  case {i}: {desc.strip()}")
def table(which):
    path = os.path.join(work, f"sweep_{which}", "points.csv")
    rows = list(csv.DictReader(open(path)))
    return [{k: v for k, v in r.items() if "wall" not in k} for r in rows]
try:
    if table("old") != table("new"):
        print("DIFFER   sweep points.csv")
        bad += 1
    else:
        print("checked  sweep points.csv (6 points)")
except FileNotFoundError as e:
    print(f"MISSING  sweep: {e}")
    bad += 1
print(f"largest relative difference of any value: {worst:.3e}")
print("SAME" if bad == 0 else f"{bad} differences")
sys.exit(1 if bad else 0)
EOF
