#!/bin/bash
# Regenerates the pictures of docs/phases.md into docs/img/.
#   bash docs/scripts/pictures_phases.sh [path/to/stresslet] [SWEEPS]
# The linear-theory pictures and the kymograph are computed here (about 15 s on 2 cores). The
# converged nonlinear pictures are redrawn from finished sweep directories under SWEEPS
# (default out/), named after their sweep files (out/fig1c_converged_linear, ...), which
# `stresslet sweep configs/sweeps/NAME.toml` writes; a missing one is skipped.
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${1:-target/release/stresslet}
SWEEPS=${2:-out}
OUT=${OUT:-out/docs_phases}
IMG=docs/img
mkdir -p "$OUT" "$IMG"
for name in fig1a fig1c_linear_theory; do
  "$S" sweep "configs/sweeps/$name.toml" --out "$OUT/$name" > /dev/null 2>&1 \
    || "$S" sweep "configs/sweeps/$name.toml" --out "$OUT/$name" --resume > /dev/null
done
cp "$OUT/fig1a/phase_diagram.png" "$IMG/fig1a_linear.png"
cp "$OUT/fig1c_linear_theory/phase_diagram.png" "$IMG/fig1c_linear.png"
"$S" run travelling --set time.t_end=1200 --out "$OUT/travelling_1200" --force > /dev/null 2>&1
"$S" plot "$OUT/travelling_1200" --field phi --out "$IMG/kymograph_travelling.png"
for pair in fig1c_converged_linear:fig1c_converged_linear fig1c_converged_exponential:fig1c_converged_exponential \
            oscillatory_converged_linear:eta_converged_linear oscillatory_converged_exponential:eta_converged_exponential; do
  sweep=${pair%%:*}; png=${pair##*:}
  if [ -f "$SWEEPS/$sweep/points.csv" ]; then
    # a resume of a finished sweep computes nothing and redraws its picture
    "$S" sweep "configs/sweeps/$sweep.toml" --out "$SWEEPS/$sweep" --resume > /dev/null
    cp "$SWEEPS/$sweep/phase_diagram.png" "$IMG/$png.png"
  fi
done
