#!/usr/bin/env bash
# The figures of docs/performance.md, in one command, on this machine:
#   1. machine probes: STREAM-like triad (GB/s) and FMA peaks (baseline x86-64 and the bond kernel's clone);
#   2. kernel microbenchmarks (bench/micro): every bond law and kernel variant, leapfrog,
#      contacts, cell binning, contact-list build, ghost pack/unpack;
#   3. the standard scene (scenes/bench/notched_bar.toml), 1 rank x 1 thread, at 1e4 and 1e5 particles
#      (1e6 with --large): ns per particle-step per phase and bytes per particle by field;
#   4. strong scaling 1x1, 1x2, 2x1 of the 1e5 scene (bench/parallel/run.sh);
#   5. with LAMMPS=/path/to/lmp set, numfrac against LAMMPS BPM on the same bar (bench/lammps/side_by_side.sh).
# Usage: [LAMMPS=/path/to/lmp] bash bench/perf/run.sh [--large] [--steps N]   (default 200 steps; the scene file
#        says 1000; the LAMMPS side-by-side always runs 1000)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
exe="$root/build/release/numfrac"
micro="$root/build/release/bench/numfrac_bench_micro"
steps=200
large=0
while [ $# -gt 0 ]; do
  case "$1" in
    --large) large=1 ;;
    --steps) steps="$2"; shift ;;
    *) echo "bench/perf/run.sh: unknown argument '$1' (expected --large or --steps N)" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$exe" ] && [ -x "$micro" ] || { echo "bench/perf: build first (cmake --preset release && cmake --build build/release)" >&2; exit 1; }
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export OMP_WAIT_POLICY=PASSIVE

echo "== machine"
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
grep -qw avx512f /proc/cpuinfo && echo "bond kernel clone: x86-64-v4 (AVX-512)" ||
  { grep -qw avx2 /proc/cpuinfo && echo "bond kernel clone: x86-64-v3 (AVX2+FMA)" || echo "bond kernel clone: baseline x86-64"; }

echo "== microbenchmarks (1 thread unless named)"
# Three repetitions each, the fastest kept: on a shared machine the others measure the neighbours.
OMP_NUM_THREADS=1 "$micro" --benchmark_min_time=0.3 --benchmark_repetitions=3 --benchmark_format=json \
  --benchmark_out="$out/micro.json" \
  --benchmark_out_format=json \
  --benchmark_filter='BM_StreamTriad|BM_FmaPeak|BM_BondKernel3D/particles:10000|BM_BondLaw3D/particles:10000/threads:1/|BM_BondLaw2D/particles:10000/threads:1/law:0|BM_Leapfrog3D/particles:10000/threads:1/|BM_ContactStep.*/particles:10000|BM_ContactListBuild3D/particles:10000|BM_CellListBuild3D/particles:10000|BM_GhostPackUnpack3D/particles:10000|BM_BondStreamed3D/particles:10000/threads:1/' \
  >/dev/null
python3 - "$out/micro.json" <<'PY'
import json, sys
runs = [r for r in json.load(open(sys.argv[1]))["benchmarks"] if r.get("run_type") == "iteration"]
best = {}
for r in runs:
    key = r["run_name"]
    time_of = lambda x: x.get("ns_per_bond", x.get("ns_per_particle", x.get("ns_per_particle_step", x.get("ns_per_ghost", -x.get("GB_per_s", x.get("GFLOP_per_s", 0))))))
    if key not in best or time_of(r) < time_of(best[key]):
        best[key] = r
runs = list(best.values())
for r in runs:
    r["name"] = r["run_name"]
by = {r["name"]: r for r in runs}
triad = by["BM_StreamTriad/threads:1/real_time"]["GB_per_s"]
fma = by["BM_FmaPeak/threads:1/real_time"]["GFLOP_per_s"]
fma_v = by["BM_FmaPeakVector/threads:1/real_time"]["GFLOP_per_s"]
print(f"triad {triad:.2f} GB/s per core; FMA peak {fma:.2f} GFLOP/s baseline, {fma_v:.2f} GFLOP/s vector clone")
laws = ["shear_beam", "euler_bernoulli", "timoshenko", "lennard_jones"]
for r in runs:
    n = r["name"]
    if "ns_per_bond" in r and "flops_per_bond" not in r:  # the streamed pass: time only
        label = n.replace("/real_time", "").replace("kernel:0", "reference").replace("kernel:1", "lanes")
        print(f"{label:<70} {r['ns_per_bond']:8.1f} ns/bond")
    elif "ns_per_bond" in r:
        gflops = r["flops_per_bond"] / r["ns_per_bond"] if "BondLaw3D" not in n or "law:3" not in n else float("nan")
        gbs = (r["bytes_per_bond"] + r["gather_bytes_per_bond"]) / r["ns_per_bond"]
        label = n.replace("/real_time", "")
        for k, law in enumerate(laws):
            label = label.replace(f"law:{k}", law)
        label = label.replace("kernel:0", "reference").replace("kernel:1", "lanes")
        print(f"{label:<70} {r['ns_per_bond']:8.1f} ns/bond  {gflops:6.2f} GFLOP/s ({100*gflops/fma_v:4.1f}% of vector peak)"
              f"  {gbs:6.2f} GB/s ({100*gbs/triad:4.0f}% of triad)")
    elif "bytes_per_particle" in r:  # integrator, contact step: baseline build, so flops against the baseline peak
        v = r.get("ns_per_particle", r.get("ns_per_particle_step"))
        gbs, gflops = r["bytes_per_particle"] / v, r["flops_per_particle"] / v
        print(f"{n.replace('/real_time', ''):<70} {v:8.1f} ns/particle  {gflops:6.2f} GFLOP/s ({100*gflops/fma:4.1f}% of baseline peak)"
              f"  {gbs:6.2f} GB/s ({100*gbs/triad:4.0f}% of triad)")
    elif "ns_per_particle" in r or "ns_per_particle_step" in r:
        v = r.get("ns_per_particle", r.get("ns_per_particle_step"))
        print(f"{n.replace('/real_time', ''):<70} {v:8.1f} ns/particle")
    elif "ns_per_ghost" in r:
        print(f"{n.replace('/real_time', ''):<70} {r['ns_per_ghost']:8.1f} ns/ghost ({r['bytes_per_second'] / 1e9:.1f} GB/s)")
PY

echo "== standard scene, 1 rank x 1 thread, $steps steps"
# spacing:size:loads (bonding.loads)
sizes="0.00827:1e4:stored 0.00384:1e5:stored 0.00384:1e5:streamed"
[ "$large" = 1 ] && sizes="$sizes 0.00178:1e6:stored 0.00178:1e6:streamed"
for entry in $sizes; do
  IFS=: read -r spacing _ loads <<< "$entry"
  settings=(--set "lattice.spacing=$spacing" --set "bonding.loads=\"$loads\"")
  OMP_NUM_THREADS=1 "$exe" run "$root/scenes/bench/notched_bar.toml" --quiet --steps "$steps" \
    "${settings[@]}" --out "$out/bar_$spacing" >/dev/null 2>"$out/bar.log" || { cat "$out/bar.log" >&2; exit 1; }
  OMP_NUM_THREADS=1 "$exe" check "$root/scenes/bench/notched_bar.toml" "${settings[@]}" 2>/dev/null |
    grep '^memory' > "$out/memory_$spacing.txt" || true
  python3 - "$out/bar_$spacing/summary.json" "$out/memory_$spacing.txt" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t = s["timings_seconds"]
n, steps = s["particles"], s["steps"]
per = lambda k: 1e9 * t[k] / (n * steps)
phases = "  ".join(f"{k} {per(k):.0f}" for k in ("bonds", "contacts", "fracture", "integrate", "diagnostics", "output"))
print(f"{n:>8} particles, loads {s['bond_loads']}: {s['ns_per_particle_step']:.0f} ns/particle-step (loop {t['loop']:.1f} s); per phase, ns: {phases};"
      f" {s.get('bonds_broken', '?')} bonds broken; {s['bytes_per_particle']:.0f} bytes/particle after the run (summary.json);"
      f" set-up {t['setup']:.1f} s, of which the time-step bound {t.get('setup_step_bound', 0.0):.1f} s")
mem = open(sys.argv[2]).read().strip()
if mem:
    print(f"          {mem}")
PY
done

echo "== strong scaling (1e5 particles, $steps steps)"
bash "$root/bench/parallel/run.sh" "$steps" 0.00384

if [ -n "${LAMMPS:-}" ]; then
  echo "== numfrac against LAMMPS BPM (1 core each, 1000 steps, bench/lammps)"
  bash "$root/bench/lammps/side_by_side.sh" 1
fi
