#!/usr/bin/env bash
# What two cores of this machine can stream: a triad a = b + 1.1 c over three arrays of 1 MB to
# 960 MB in all, on one and on two OpenMP threads (best of 50 repetitions), in GB/s. The
# memory-bound passes of a step (stage combinations, the operator's per-mode passes, the
# transforms' copies) cannot scale with threads better than this does (docs/performance.md).
#
#   docs/scripts/bandwidth.sh        (needs gcc with OpenMP)
set -euo pipefail
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/triad.c" <<'C'
#include <stdio.h>
#include <stdlib.h>
#include <omp.h>
int main(int argc, char **argv) {
  size_t n = strtoul(argv[1], 0, 10);
  int reps = atoi(argv[2]);
  double *a = malloc(n * 8), *b = malloc(n * 8), *c = malloc(n * 8);
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) { a[i] = 1; b[i] = 2; c[i] = 3; }
  double best = 1e9;
  for (int r = 0; r < reps; r++) {
    double t = omp_get_wtime();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) a[i] = b[i] + 1.1 * c[i];
    t = omp_get_wtime() - t;
    if (t < best) best = t;
  }
  printf("%.1f", 3.0 * n * 8 / best / 1e9);
  return a[n / 2] > 0 ? 0 : 1;
}
C
gcc -O3 -march=native -fopenmp "$work/triad.c" -o "$work/triad"
echo "| arrays in all | 1 thread GB/s | 2 threads GB/s | ratio |"
echo "|---|---|---|---|"
for n in 40000 400000 4000000 40000000; do
  one=$(OMP_NUM_THREADS=1 "$work/triad" "$n" 50)
  two=$(OMP_NUM_THREADS=2 "$work/triad" "$n" 50)
  printf '| %.1f MB | %s | %s | %.2f |\n' "$(echo "3 * $n * 8 / 1000000" | bc -l)" "$one" "$two" "$(echo "$two / $one" | bc -l)"
done
