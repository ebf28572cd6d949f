#!/usr/bin/env bash
# Resolution study of the 2D flow-line calving (scenes/glacier_flowline_2d.toml): the scene run at several
# lattice spacings, and per spacing the first calving, the icebergs, the calved volume and the sizes, from the
# runs' icebergs.csv and calving.csv (docs/calving.md, "Resolution"). Usage:
#   bash bench/calving/resolution.sh [OUT_DIR] [SPACING ...]     (default: out/calving_resolution 40.0 28.0 20.0)
# Each run is one rank, one thread (NUMFRAC, default build/release/numfrac); the table is OUT_DIR/resolution.md.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
numfrac="${NUMFRAC:-$root/build/release/numfrac}"
out="${1:-out/calving_resolution}"
shift || true
spacings=("$@")
[ ${#spacings[@]} -gt 0 ] || spacings=(40.0 28.0 20.0)
mkdir -p "$out"
for s in "${spacings[@]}"; do
  run="$out/spacing_$s"
  start=$(date +%s.%N)
  "$numfrac" run "$root/scenes/glacier_flowline_2d.toml" --set "lattice.spacing=$s" --threads 1 --quiet --out "$run" \
    > "$run.log" 2>&1
  end=$(date +%s.%N)
  echo "$s $(echo "$end - $start" | bc)" > "$run.wall"
  "$numfrac" calving "$run" >> "$run.log" 2>&1 || true
done
python3 "$here/resolution_table.py" "$out" "${spacings[@]}" | tee "$out/resolution.md"
