#!/bin/bash
# numfrac parameter sweep as a Slurm job array: one run per combination of the values of up to two scene keys
# (e.g. bond strengths x disorder seeds), each in its own output directory.
#
#   SCENE=scenes/impact_disc_2d.toml SWEEP_A="materials.rock.tensile_strength=2.5e6,5e6,1e7" SWEEP_B="fracture.seed=1,2,3" \
#     sbatch --array=0-8 jobscripts/array.slurm
#
# Parameters (environment variables, with defaults; sbatch passes the submitting shell's environment on):
#   SCENE         scene file                                         (scenes/default.toml)
#   SWEEP_A       KEY=V1,V2,...: the first key and its values        (required)
#   SWEEP_B       KEY=W1,W2,...: the second key and its values       (none: a sweep of SWEEP_A alone)
#   OUT           the sweep's directory; task i writes OUT/<i>_<KEY>=<V>_<KEY>=<W>/
#                                                                    (out/<job name>-<array job id>)
#   NUMFRAC       the numfrac executable                             (numfrac, from PATH)
#   NUMFRAC_ARGS  more `numfrac run` options for every run, e.g. "--steps 2000 --quiet"
#   MODULES       Cray modules to load where `module` exists         (PrgEnv-gnu cray-mpich cray-hdf5-parallel)
# Task i runs value i % len(A) of SWEEP_A and i / len(A) of SWEEP_B, so --array=0-(len(A)*len(B)-1) runs all
# of them; a task index past the end fails with a message. Each run is as jobscripts/run.slurm's: R ranks x
# T threads from --ntasks and --cpus-per-task (one rank x one core per task by default: many small runs).
#SBATCH --job-name=numfrac-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --hint=nomultithread
#SBATCH --time=01:00:00
#SBATCH --signal=TERM@120
#SBATCH --output=numfrac-sweep-%A_%a.out

set -euo pipefail

SCENE="${SCENE:-scenes/default.toml}"
NUMFRAC="${NUMFRAC:-numfrac}"
OUT="${OUT:-out/${SLURM_JOB_NAME:-numfrac-sweep}-${SLURM_ARRAY_JOB_ID:-local}}"
task="${SLURM_ARRAY_TASK_ID:-0}"
threads="${SLURM_CPUS_PER_TASK:-1}"

[ -n "${SWEEP_A:-}" ] || { echo "numfrac sweep: SWEEP_A is not set (expected KEY=V1,V2,...)" >&2; exit 2; }
split_sweep() {  # NAME KEY=V1,V2 -> key in sweep_key, values in sweep_values
  case "$2" in
    *=*) ;;
    *) echo "numfrac sweep: $1='$2' is not KEY=V1,V2,..." >&2; exit 2 ;;
  esac
  sweep_key="${2%%=*}"
  IFS=, read -r -a sweep_values <<<"${2#*=}"
  [ ${#sweep_values[@]} -gt 0 ] || { echo "numfrac sweep: $1 has no values" >&2; exit 2; }
}
split_sweep SWEEP_A "${SWEEP_A}"
key_a="${sweep_key}" values_a=("${sweep_values[@]}")
key_b="" values_b=("")
if [ -n "${SWEEP_B:-}" ]; then
  split_sweep SWEEP_B "${SWEEP_B}"
  key_b="${sweep_key}" values_b=("${sweep_values[@]}")
fi
count=$((${#values_a[@]} * ${#values_b[@]}))
if [ "${task}" -ge "${count}" ]; then
  echo "numfrac sweep: task ${task} is past the ${count} combinations (submit with --array=0-$((count - 1)))" >&2
  exit 2
fi
value_a="${values_a[$((task % ${#values_a[@]}))]}"
value_b="${values_b[$((task / ${#values_a[@]}))]}"

sets=(--set "${key_a}=${value_a}")
name="${task}_${key_a}=${value_a}"
if [ -n "${key_b}" ]; then
  sets+=(--set "${key_b}=${value_b}")
  name="${name}_${key_b}=${value_b}"
fi
dir="${OUT}/${name}"

if command -v module >/dev/null 2>&1; then
  for m in ${MODULES-PrgEnv-gnu cray-mpich cray-hdf5-parallel}; do
    module load "$m" || echo "numfrac: module load $m failed; going on with the environment as it is" >&2
  done
fi
export OMP_NUM_THREADS="${threads}" OMP_PLACES=cores OMP_PROC_BIND=close
export SRUN_CPUS_PER_TASK="${threads}"

echo "numfrac sweep task ${task} of ${count} (job ${SLURM_JOB_ID:-local}): ${sets[*]} -> ${dir}"
status=0
# shellcheck disable=SC2086  # NUMFRAC_ARGS is a list of options
srun --cpu-bind=cores "${NUMFRAC}" run "${SCENE}" --out "${dir}" --threads "${threads}" "${sets[@]}" ${NUMFRAC_ARGS:-} ||
  status=$?
echo "numfrac sweep task ${task}: exit status ${status}"
exit "${status}"
