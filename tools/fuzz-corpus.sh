#!/usr/bin/env bash
# Seed corpora for the libFuzzer targets (tests/fuzz, the fuzz preset), written under DIR (default
# build/fuzz/corpus): scene/ holds every shipped scene; particles/ small CSV particle and bond files (the first
# byte: bit 0 the dimension, 0: 2D, 1: 3D; bit 1 the reader, 0: particles, 1: bonds); particles_h5/
# fuzz_particle_h5's descriptions of HDF5 particle files (the first byte: the dimension); checkpoint/
# fuzz_checkpoint_reader's edit lists (op, table or string, arguments), one seed per edit and target; snapshot/ the
# snapshots.h5 of a short run of a small plate, written by NUMFRAC (default build/release/numfrac; skipped
# when it is not built).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/fuzz/corpus}
numfrac=${NUMFRAC:-build/release/numfrac}
mkdir -p "$out/scene" "$out/particles" "$out/particles_h5" "$out/snapshot" "$out/checkpoint"

for scene in scenes/*.toml scenes/*/*.toml; do
  [ -f "$scene" ] && cp "$scene" "$out/scene/$(echo "$scene" | tr / _)"
done

# seed NAME CASE_BYTE TEXT: one particles/ seed.
seed() { { printf "\\x$(printf %02x "$2")"; printf '%s' "$3"; } > "$out/particles/$1"; }
seed csv2d 0 $'# 2D\nx,y,radius\n0,0,0.001\n0.002,0,0.001\n0.001,0.0017,0.001\n'
seed csv3d 1 $'x,y,z,radius,material\n0,0,0,0.001,rock\n0.002,0,0,0.001,1\n0,0.002,0,0.001,ice\n'
seed csv3d_motion 1 $'x,y,z,radius,vx,vy,vz,wx,wy,wz\n0,0,0,0.001,1,0,0,0,0,1\n0.002,0,0,0.001,-1,0,0,0,0,0\n'
seed csv2d_motion 0 $'x,y,radius,material,vx,vy,wz\n0,0,0.001,rock,1,2,3\n0.002,0,0.001,ice,0,0,0\n'
seed bonds 2 $'# bonds\ni,j\n0,1\n1,2\n2,3\n3,0\n'
# HDF5 seeds: fuzz_particle_file's description of the datasets (per dataset of position, radius, material,
# bonds, velocity, angular_velocity: a shape byte (bit 0 present, 1 rank 2, 2 integers, 3 raw 8-byte values),
# rows, columns, then the values, here small integers: mm for lengths).
python3 - "$out/particles_h5" <<'PY'
import sys
def dataset(shape, rows, cols, values):
    return bytes([shape, rows, cols]) + bytes(v & 0xFF for v in values)
three_d = bytes([(2 << 1) | 1]) + dataset(3, 3, 3, [0, 0, 0, 2, 0, 0, 0, 2, 0]) + dataset(1, 3, 0, [1, 1, 1]) \
    + dataset(5, 3, 0, [0, 1, 0]) + dataset(7, 2, 2, [0, 1, 1, 2]) + dataset(3, 3, 3, [0] * 9) + dataset(3, 3, 3, [1] * 9)
two_d = bytes([2 << 1]) + dataset(3, 3, 2, [0, 0, 2, 0, 1, 2]) + dataset(1, 3, 0, [1, 1, 1]) + bytes([0, 0, 0]) \
    + dataset(1, 3, 0, [5, 5, 5])
open(f"{sys.argv[1]}/h5_3d", "wb").write(three_d)
open(f"{sys.argv[1]}/h5_2d", "wb").write(two_d)
PY
# Checkpoint edits: each of the 16 operations on each of the first 7 tables or strings, with arguments 1, 2, 3.
python3 - "$out/checkpoint" <<'PY'
import sys
for op in range(16):
    for pick in range(7):
        open(f"{sys.argv[1]}/edit_{op:02d}_{pick}", "wb").write(bytes([op, pick, 1, 2, 3, 0, 0, 0, 0, 0, 0]))
PY
if [ -x "$numfrac" ]; then
  work=$(mktemp -d)
  cat > "$work/plate.toml" <<'TOML'
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.3
tensile_strength = 1.0e5
shear_strength = 2.0e5
[lattice]
type = "triangular"
spacing = 0.1
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.5, 0.3] }
[groups.pull]
region = { type = "box", min = [0.45, -1.0], max = [1.0, 1.0] }
velocity = [1.0, 0.0]
[time]
dt = "auto"
steps = 20
[output]
snapshot_every = 10
TOML
  "$numfrac" run "$work/plate.toml" --out "$work/out" --threads 1 --quiet > /dev/null 2>&1
  cp "$work/out/snapshots.h5" "$out/snapshot/plate.h5"
  rm -rf "$work"
fi
echo "fuzz corpus: $(ls "$out/scene" | wc -l) scenes, $(ls "$out/particles" | wc -l) CSV and $(ls "$out/particles_h5" | wc -l) HDF5 particle files, $(ls "$out/snapshot" | wc -l) snapshot files, $(ls "$out/checkpoint" | wc -l) checkpoint edits in $out"
