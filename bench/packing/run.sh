#!/usr/bin/env bash
# Random-packing generator benchmark: builds bench/packing/cube_1e6.toml at about 1e4, 1e5 and 1e6 spheres
# with `numfrac packing` (generation, tiling, bonding and the HDF5 export) and prints the wall time and the
# time per particle, so the O(N) growth can be read off. Usage: bash bench/packing/run.sh [threads] [tile]
set -euo pipefail
cd "$(dirname "$0")/../.."
threads=${1:-2}
tile=${2:-20000}
numfrac=build/release/numfrac
[[ -x $numfrac ]] || { echo "build first: cmake --preset release && cmake --build --preset release" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf "%-10s %-12s %-10s %-10s %s\n" edge_m particles bonds seconds ns_per_particle
for edge in 0.041 0.088 0.19; do
  start=$(date +%s.%N)
  line=$(OMP_NUM_THREADS=$threads $numfrac packing bench/packing/cube_1e6.toml --out "$out/p.h5" \
         --set "geometry.shape.max=[$edge, $edge, $edge]" --set "packing.tile_particles=$tile" | grep '^particles')
  end=$(date +%s.%N)
  n=$(echo "$line" | awk '{print $2}' | tr -d ,)
  bonds=$(echo "$line" | awk '{print $4}')
  awk -v e="$edge" -v n="$n" -v b="$bonds" -v s="$start" -v t="$end" \
    'BEGIN { printf "%-10s %-12s %-10s %-10.2f %.0f\n", e, n, b, t - s, 1e9 * (t - s) / n }'
done
