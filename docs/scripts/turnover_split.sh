#!/bin/bash
# Regenerates the numbers of docs/accuracy.md, "Turnover: explicit or split", and the
# bursting run of docs/phases.md with its picture: the stalled
# Fig. 1c point (B = 4, zeta_avg = 3.65, seed 3, exponential unbinding) with both treatments,
# and the error table on the same scene to t = 20 against an explicit tol = 1e-9 reference.
# The order and stiff-state figures are printed by `cargo test --release --test integration
# turnover -- --nocapture`.
#   bash docs/scripts/turnover_split.sh [path/to/stresslet]   (default: target/release/stresslet)
# Needs a python with h5py and numpy for the error table ($PYTHON, default python3).
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${1:-target/release/stresslet}
OUT=${OUT:-out/docs_turnover}
mkdir -p "$OUT"
POINT=(--set params.B=4 --set params.zeta_avg=3.65 --set params.unbinding='"exponential"'
  --set initial.kind='"noise"' --set initial.seed=3 --set domain.n=128 --set domain.adaptive=true
  --set domain.n_max=1024 --set output.every=0.5)
run() { "$S" run s3 "${POINT[@]}" "$@" --force > /dev/null 2>&1 || true; }   # stalled/unresolved exit non-zero
summary() { python3 -c "import json,sys; d=json.load(open(sys.argv[1]+'/summary.json')); print(sys.argv[1], d['status'], 't =', round(d['t_final'], 3), 'steps', d['steps'], 'rhs', d['rhs_evals'], 'wall', round(d['wall_seconds'], 2), 's')" "$1"; }
run --set time.t_end=20 --set time.tol=1e-9 --out "$OUT/ref20"
for tv in explicit split; do
  for tol in 1e-6 1e-8; do
    run --set time.t_end=20 --set time.tol=$tol --set time.turnover=\"$tv\" --out "$OUT/${tv}_$tol"
    summary "$OUT/${tv}_$tol"
  done
done
"${PYTHON:-python3}" - "$OUT" <<'PY'
import h5py, numpy as np, sys
out = sys.argv[1]
ref = h5py.File(f"{out}/ref20/run.h5", "r")["final"]
for tv in ("explicit", "split"):
    for tol in ("1e-6", "1e-8"):
        f = h5py.File(f"{out}/{tv}_{tol}/run.h5", "r")["final"]
        err = max(float(np.max(np.abs(f[k][()] - ref[k][()]))) for k in ref)
        print(f"{tv:8s} tol {tol}: max error at t = 20 {err:.2e}")
PY
# the whole run: explicit stalls, split goes on
for tv in explicit split; do
  run --set time.t_end=1000 --set time.turnover=\"$tv\" --out "$OUT/full_$tv"
  summary "$OUT/full_$tv"
done
# the one stalled Fig. 1c run the split carries to t = 1000 (B = 5, zeta_avg = 4.0, seed 3),
# at tol = 1e-6 and 1e-7, and its kymograph (docs/phases.md; about 6 and 12 minutes)
BURST=(--set params.B=5 --set params.zeta_avg=4.0 --set params.unbinding='"exponential"'
  --set initial.kind='"noise"' --set initial.seed=3 --set domain.n=128 --set domain.adaptive=true
  --set domain.n_max=1024 --set output.every=0.5 --set time.t_end=1000 --set time.turnover='"split"')
for tol in 1e-6 1e-7; do
  "$S" run s3 "${BURST[@]}" --set time.tol=$tol --out "$OUT/bursts_$tol" --force > /dev/null 2>&1 || true
  summary "$OUT/bursts_$tol"
done
"$S" plot "$OUT/bursts_1e-6" --field phi --out docs/img/bursts_exponential_phi.png
