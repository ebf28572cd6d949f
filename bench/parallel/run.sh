#!/usr/bin/env bash
# Strong scaling of the standard benchmark scene on this machine: 1 rank x 1 thread (the baseline), 1 rank x 2
# threads and 2 ranks x 1 thread, in one run so the ratios share the machine state.
# Usage: bash bench/parallel/run.sh [STEPS] [SPACING]   (defaults: 300 steps, spacing 0.00384 m = ~1e5 particles)
# Prints one line per configuration: loop seconds, ns per particle-step (wall), speed-up over 1 x 1, and the
# phase times of the slowest rank (summary.json "timings_seconds").
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
exe="$root/build/release/numfrac"
steps="${1:-300}"
spacing="${2:-0.00384}"
[ -x "$exe" ] || { echo "bench/parallel: build first (cmake --preset release && cmake --build build/release)" >&2; exit 1; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_WAIT_POLICY=PASSIVE
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
run() {  # name ranks threads
  local dir="$out/$1"
  OMP_NUM_THREADS="$3" mpiexec -n "$2" --oversubscribe --bind-to none "$exe" run "$root/scenes/bench/notched_bar.toml" \
    --quiet --steps "$steps" --set "lattice.spacing=$spacing" --out "$dir" >/dev/null 2>"$out/$2x$3.log" || { cat "$out/$2x$3.log" >&2; exit 1; }
  python3 - "$dir/summary.json" "$1" "$out/base" <<'PY'
import json, sys, os
s = json.load(open(sys.argv[1]))
loop = s["timings_seconds"]["loop"]
base_file = sys.argv[3]
if not os.path.exists(base_file):
    open(base_file, "w").write(str(loop))
base = float(open(base_file).read())
t = s["timings_seconds"]
phases = " ".join(f"{k} {t[k]:.2f}" for k in ("bonds", "contacts", "fracture", "integrate", "halo", "reduce"))
print(f"{sys.argv[2]:>12}: {s['particles']} particles, {s['steps']} steps, loop {loop:.2f} s, "
      f"{s['ns_per_particle_step']:.0f} ns/particle-step (wall), speed-up {base / loop:.2f}x  [{phases} s]")
PY
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
run "1 rank x 1" 1 1
run "1 rank x 2" 1 2
run "2 ranks x 1" 2 1
