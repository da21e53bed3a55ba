#!/bin/bash
# Regenerates the pictures of docs/2d.md (the runs of its tables, at their stated grids and
# initial conditions) with `stresslet run` and `stresslet plot`, into docs/img/.
#   bash docs/scripts/pictures_2d.sh [path/to/stresslet]   (default: target/release/stresslet)
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${1:-target/release/stresslet}
OUT=${OUT:-out/docs_2d}
IMG=docs/img
mkdir -p "$OUT" "$IMG"
MODES='initial.modes=[{field="phi",n=[3,1],amp=0.05,phase=0.0},{field="phi",n=[1,2],amp=0.04,phase=0.0},{field="phi",n=[2,-3],amp=0.03,phase=0.0}]'
run() { "$S" run "$@" --force > /dev/null 2>&1 || true; }   # blow-up and unresolved stops exit non-zero
run chains_2d --out "$OUT/chains_2d"
"$S" plot "$OUT/chains_2d" --field phi --out "$IMG/chains_2d_phi.png"
"$S" plot "$OUT/chains_2d" --field eps --out "$IMG/chains_2d_eps.png"
"$S" plot "$OUT/chains_2d" --field phi --t 5 --out "$IMG/chains_2d_phi_t5.png"
run chains_2d --set 'initial.kind="modes"' --set "$MODES" --set domain.nx=256 --set domain.ny=256 --out "$OUT/chains_2d_modes_256"
"$S" plot "$OUT/chains_2d_modes_256" --field phi --out "$IMG/chains_2d_modes_256_phi.png"
run cell_anchors_2d --out "$OUT/cell_anchors_2d"
"$S" plot "$OUT/cell_anchors_2d" --field phi --out "$IMG/cell_anchors_2d_phi.png"
"$S" plot "$OUT/cell_anchors_2d" --field eps --out "$IMG/cell_anchors_2d_eps.png"
"$S" plot "$OUT/cell_anchors_2d" --field phi --t 1.5 --out "$IMG/cell_anchors_2d_phi_t1.5.png"
run cell_anchors_2d --set domain.nx=256 --set domain.ny=256 --out "$OUT/cell_anchors_2d_256"
"$S" plot "$OUT/cell_anchors_2d_256" --field phi --out "$IMG/cell_anchors_2d_256_phi.png"
