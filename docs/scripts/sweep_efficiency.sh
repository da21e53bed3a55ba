#!/usr/bin/env bash
# Parallel efficiency of a nonlinear sweep on two threads: the same 36-point sweep (the swap
# scene at n = 128 to t = 600 over zeta_avg x three seeds: damped, swap and travelling points of
# unequal cost) with --threads 1 and --threads 2, each timed as a whole command (writing
# points.csv, sweep.h5 and the picture included), alternated over three rounds. Efficiency =
# T1 / (2 T2), median of the rounds. The two runs' points.csv are also compared (wall times
# aside): parallel sweeps compute the same numbers.
#
#   docs/scripts/sweep_efficiency.sh [STRESSLET_BIN]
set -euo pipefail
bin=${1:-target/release/stresslet}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/sweep.toml" <<'TOML'
description = "sweep_efficiency: 36 nonlinear points of unequal cost"
scene = "swap"
kind = "nonlinear"
repeats = 3
set = { "domain.n" = 128, "time.t_end" = 600.0, "output.every" = 1.0 }
[[axis]]
key = "params.zeta_avg"
linspace = [3.0, 4.1, 12]
TOML
t1s=(); t2s=()
for round in 1 2 3; do
  for threads in 1 2; do
    rm -rf "$work/out$threads"
    start=$(date +%s.%N)
    "$bin" sweep "$work/sweep.toml" --out "$work/out$threads" --threads "$threads" > /dev/null 2>&1
    end=$(date +%s.%N)
    t=$(echo "$end - $start" | bc -l)
    if [ "$threads" = 1 ]; then t1s+=("$t"); else t2s+=("$t"); fi
    printf 'round %d, %d thread(s): %.2f s\n' "$round" "$threads" "$t"
  done
done
python3 - "$work" "${t1s[@]}" "${t2s[@]}" <<'PY'
import csv, statistics, sys
work = sys.argv[1]
t = [float(v) for v in sys.argv[2:]]
t1, t2 = t[:3], t[3:]
eff = [a / (2 * b) for a, b in zip(t1, t2)]
def rows(d):
    return [{k: v for k, v in r.items() if "wall" not in k} for r in csv.DictReader(open(f"{work}/{d}/points.csv"))]
same = rows("out1") == rows("out2")
classes = sorted({r["class"] for r in rows("out1")})
print(f"points: 36 ({', '.join(classes)}); results on 1 and 2 threads {'identical' if same else 'DIFFER'}")
print(f"T1 median {statistics.median(t1):.2f} s, T2 median {statistics.median(t2):.2f} s")
print(f"parallel efficiency T1 / (2 T2): median {statistics.median(eff):.3f} (rounds: {', '.join(f'{e:.3f}' for e in eff)})")
sys.exit(0 if same else 1)
PY
