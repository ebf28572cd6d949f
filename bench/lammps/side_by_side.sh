#!/usr/bin/env bash
# numfrac against LAMMPS BPM on the standard scene, one core each, in one run (bench/README.md: the LAMMPS
# build and what is compared): numfrac's notched bar (scenes/bench/notched_bar.toml, ~1e5 particles, 1 rank x
# 1 thread) and the same FCC bar in LAMMPS (bench/lammps/notched_bar.in, 100,352 spheres, one process, one
# thread), 1000 steps each, PAIRS times in turn, both pinned to the same core.
# Usage: LAMMPS=/path/to/lmp bash bench/lammps/side_by_side.sh [PAIRS]   (default 2; about 2.5 min per pair on
# an idle 2-core EPYC VM)
# Prints each run's loop time and ns per particle-step (loop seconds / (particles x steps); set-up excluded
# in both), then the ratio LAMMPS / numfrac of the pairs' sums.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
exe="${NUMFRAC:-$root/build/release/numfrac}"
pairs="${1:-2}"
steps=1000
[ -n "${LAMMPS:-}" ] && [ -x "$LAMMPS" ] || { echo "bench/lammps: set LAMMPS to a LAMMPS binary (bench/README.md)" >&2; exit 1; }
[ -x "$exe" ] || { echo "bench/lammps: build numfrac first (cmake --preset release && cmake --build build/release)" >&2; exit 1; }
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE
core="${CORE:-0}"

run_numfrac() {  # pair
  taskset -c "$core" "$exe" run "$root/scenes/bench/notched_bar.toml" --quiet --steps "$steps" \
    --out "$out/numfrac_$1" >/dev/null 2>"$out/numfrac.log" || { cat "$out/numfrac.log" >&2; exit 1; }
  python3 - "$out/numfrac_$1/summary.json" <<'PY' | tee -a "$out/numfrac.txt"
import json, sys
s = json.load(open(sys.argv[1]))
loop = s["timings_seconds"]["loop"]
print(f"numfrac: {s['particles']} particles, {s['steps']} steps, loop {loop:.2f} s, "
      f"{1e9 * loop / (s['particles'] * s['steps']):.0f} ns/particle-step, {s.get('bonds_broken', '?')} bonds broken")
PY
}
run_lammps() {  # pair
  (cd "$out" && taskset -c "$core" "$LAMMPS" -in "$root/bench/lammps/notched_bar.in" -var nsteps "$steps" \
    -log "$out/lammps_$1.log" -screen none) || { tail -20 "$out/lammps_$1.log" >&2; exit 1; }
  python3 - "$out/lammps_$1.log" <<'PY' | tee -a "$out/lammps.txt"
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
if not m:
    sys.exit("bench/lammps: no 'Loop time' line in the LAMMPS log")
loop, procs, steps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
rows = re.findall(r"^\s+(\d+)\s+(\d+)\s+\S+\s+\S+\s+(\S+)\s*$", text, re.M)
bonds = f", bonds {float(rows[0][2]):.0f} -> {float(rows[-1][2]):.0f}" if rows else ""
print(f"LAMMPS:  {atoms} particles, {steps} steps, loop {loop:.2f} s, {1e9 * loop / (atoms * steps):.0f} "
      f"ns/particle-step ({procs} process{bonds})")
PY
}

echo "machine: $(nproc --all) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg); core $core"
for pair in $(seq 1 "$pairs"); do
  run_numfrac "$pair"
  run_lammps "$pair"
done
python3 - "$out/numfrac.txt" "$out/lammps.txt" <<'PY'
import re, sys
per = lambda f: [float(x) for x in re.findall(r"([0-9.]+) ns/particle-step", open(f).read())]
n, l = per(sys.argv[1]), per(sys.argv[2])
print(f"ns/particle-step, mean of {len(n)}: numfrac {sum(n) / len(n):.0f}, LAMMPS {sum(l) / len(l):.0f}; "
      f"LAMMPS / numfrac = {sum(l) / sum(n):.2f}x (pairs: {', '.join(f'{b / a:.2f}' for a, b in zip(n, l))})")
PY
