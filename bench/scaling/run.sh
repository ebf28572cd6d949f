#!/usr/bin/env bash
# Strong and weak scaling of the benchmark scene (scenes/bench/notched_bar.toml), then the CSV and the plots.
#
#   bash bench/scaling/run.sh [options]                 plain driver: mpiexec on this machine
#   sbatch bench/scaling/scaling.slurm [options]        the same inside one Slurm allocation, one srun per point
#
# Options (defaults in brackets):
#   --study strong|weak|both   [both]
#   --ranks "R1 R2 ..."        rank counts [1 2 4]
#   --threads T                OpenMP threads per rank [1]
#   --steps N                  steps per run [200]
#   --spacing S                lattice spacing of the 1-rank run, m [0.008: 11,457 spheres]
#   --out DIR                  results [bench/scaling/results]
#   --launcher mpiexec|srun    [mpiexec; scaling.slurm passes srun]
#   --numfrac EXE              [build/release/numfrac]
#   --predict                  then bench/scaling/predict.py DIR (its partitions made afresh): the predicted
#                              curve to 10^4 ranks beside the measured points (DIR/prediction.csv,
#                              DIR/scaling_prediction.png)
#   --point I                  run only the I-th point (0-based, strong points first, then weak) and collect:
#                              what each task of a job array does (scaling.slurm with --array)
#
# Strong scaling keeps the scene; weak scaling grows it with R (spacing S x R^(-1/3): the 3D lattice's
# particle count is proportional to spacing^-3, so the particles per rank stay about the same).
# A point with R x T above the cores it may use (nproc, or the allocation's CPUs under Slurm) is run
# oversubscribed and marked so in the CSV and the plots. Each run leaves in DIR/<study>/r<R>_t<T>/: the run's
# summary.json and diagnostics.csv, meta.json (study, ranks, threads, cores, oversubscribed, spacing, launcher)
# and partition.txt (`numfrac partition` for R ranks: imbalance, ghosts, halo bytes). At the end
# bench/scaling/collect.py writes DIR/scaling.csv and DIR/*.png.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
scene="$root/scenes/bench/notched_bar.toml"
study=both ranks="1 2 4" threads=1 steps=200 spacing=0.008 out="$root/bench/scaling/results" launcher=mpiexec
numfrac="$root/build/release/numfrac"
point=""
predict=false
while [ $# -gt 0 ]; do
  case "$1" in
    --predict) predict=true; shift; continue ;;
    --study) study="$2" ;;
    --ranks) ranks="$2" ;;
    --threads) threads="$2" ;;
    --steps) steps="$2" ;;
    --spacing) spacing="$2" ;;
    --out) out="$2" ;;
    --launcher) launcher="$2" ;;
    --numfrac) numfrac="$2" ;;
    --point) point="$2" ;;
    *) echo "bench/scaling: unknown option '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
  shift 2
done
case "$study" in strong) studies=(strong) ;; weak) studies=(weak) ;; both) studies=(strong weak) ;;
  *) echo "bench/scaling: --study must be strong, weak or both, not '$study'" >&2; exit 2 ;; esac
case "$launcher" in mpiexec | srun) ;; *) echo "bench/scaling: --launcher must be mpiexec or srun" >&2; exit 2 ;; esac
[ -x "$numfrac" ] || { echo "bench/scaling: $numfrac not found: build first (cmake --build --preset release --target numfrac)" >&2; exit 1; }
python="${NUMFRAC_PYTHON:-python3}"
"$python" -c 'import matplotlib' 2>/dev/null || python=/usr/bin/python3

cores="$(nproc)"
if [ "$launcher" = srun ]; then
  cores="${SLURM_CPUS_ON_NODE:-$cores}"
  [ -n "${SLURM_JOB_NUM_NODES:-}" ] && cores=$((cores * SLURM_JOB_NUM_NODES))
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_pml=ob1
# Oversubscribed ranks waiting for messages give up their core; threads sleep at barriers.
export OMPI_MCA_mpi_yield_when_idle=1 OMP_WAIT_POLICY=PASSIVE
mkdir -p "$out"
echo "bench/scaling: $(hostname), $cores cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), load $(cut -d' ' -f1-3 /proc/loadavg)"

index=-1
for s in "${studies[@]}"; do
  for r in $ranks; do
    index=$((index + 1))
    [ -z "$point" ] || [ "$point" -eq "$index" ] || continue
    sp="$spacing"
    [ "$s" = weak ] && sp="$("$python" -c "print(f'{$spacing * $r ** (-1 / 3):.6g}')")"
    dir="$out/$s/r${r}_t${threads}"
    rm -rf "$dir"
    mkdir -p "$dir"
    over=false
    [ $((r * threads)) -gt "$cores" ] && over=true
    "$numfrac" partition "$scene" --ranks "$r" --set "lattice.spacing=$sp" >"$dir/partition.txt" 2>&1 ||
      { cat "$dir/partition.txt" >&2; echo "bench/scaling: numfrac partition of the $s point on $r ranks failed" >&2; exit 1; }
    args=(run "$scene" --quiet --steps "$steps" --threads "$threads" --set "lattice.spacing=$sp" --out "$dir/run")
    if [ "$launcher" = srun ]; then
      srun_opts=(--ntasks="$r" --cpus-per-task="$threads" --cpu-bind=cores)
      $over && srun_opts=(--ntasks="$r" --cpus-per-task=1 --overcommit --cpu-bind=none)
      OMP_NUM_THREADS="$threads" SRUN_CPUS_PER_TASK="$threads" srun "${srun_opts[@]}" "$numfrac" "${args[@]}" >"$dir/log.txt" 2>&1
    else
      OMP_NUM_THREADS="$threads" mpiexec -n "$r" --oversubscribe --bind-to none "$numfrac" "${args[@]}" >"$dir/log.txt" 2>&1
    fi || { cat "$dir/log.txt" >&2; echo "bench/scaling: the $s run on $r ranks failed" >&2; exit 1; }
    cp "$dir/run/summary.json" "$dir/run/diagnostics.csv" "$dir/"
    rm -rf "$dir/run"
    cat >"$dir/meta.json" <<EOF
{"study": "$s", "ranks": $r, "threads": $threads, "cores": $cores, "oversubscribed": $over, "spacing": $sp,
 "steps": $steps, "launcher": "$launcher", "load": "$(cut -d' ' -f1-3 /proc/loadavg)"}
EOF
    echo "bench/scaling: $s r=$r t=$threads spacing=$sp$($over && echo ' (oversubscribed)'): $(grep -m1 -o '"loop": [0-9.e+-]*' "$dir/summary.json")"
  done
done
"$python" "$root/bench/scaling/collect.py" "$out"
if $predict; then
  # Partitions made by this numfrac only (predict.py reuses the files it finds).
  rm -rf "$out/predict"
  "$python" "$root/bench/scaling/predict.py" "$out" --numfrac "$numfrac"
fi
