#!/bin/bash
# Regenerates the pictures of docs/accuracy.md (the two error-against-cost tables) and
# docs/blowup.md (the S1 collapses from its modes and from noise) with the commands those
# pages give, into docs/img/.
#   bash docs/scripts/pictures_numerics.sh [path/to/stresslet]   (default: target/release/stresslet)
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${1:-target/release/stresslet}
OUT=${OUT:-out/docs_numerics}
IMG=docs/img
mkdir -p "$OUT" "$IMG"
"$S" convergence s1_modes --t-end 3 --out "$OUT/s1_modes-convergence" > /dev/null
cp "$OUT/s1_modes-convergence/convergence.png" "$IMG/convergence_s1.png"
"$S" convergence travelling --set domain.n=512 --set initial.kind=modes \
  --set 'initial.modes=[{field="phi",n=5,amp=0.1,phase=0.0},{field="phi",n=6,amp=0.05,phase=1.0}]' \
  --t-end 50 --out "$OUT/travelling-convergence" > /dev/null
cp "$OUT/travelling-convergence/convergence.png" "$IMG/convergence_travelling.png"
# the blow-up runs stop at their singularity (exit 4)
"$S" run s1_modes --set domain.n=1024 --out "$OUT/s1_modes" --force > /dev/null 2>&1 || true
"$S" blowup "$OUT/s1_modes/run.h5" --range 1,8 > /dev/null
"$S" run s1 --set time.t_end=7 --out "$OUT/s1" --force > /dev/null 2>&1 || true   # the scene itself ends at 5.8
"$S" blowup "$OUT/s1/run.h5" --range 1,8 > /dev/null
cp "$OUT/s1_modes/blowup.png" "$IMG/blowup_s1_modes.png"
cp "$OUT/s1/blowup.png" "$IMG/blowup_s1_noise.png"
