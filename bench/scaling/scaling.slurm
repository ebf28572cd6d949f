#!/bin/bash
# Strong and weak scaling under Slurm (bench/scaling/run.sh with srun), two ways:
#
#   sbatch --ntasks=4 bench/scaling/scaling.slurm [run.sh options]
#       one allocation, one `srun` step per point, one after the other: every point on the same nodes
#   sbatch --ntasks=4 --array=0-5 bench/scaling/scaling.slurm [run.sh options]
#       a job array, task I runs point I (strong points first, then weak) and collects what is there, so the
#       last task to end leaves the whole CSV; points may land on different nodes at different times
#
# --ntasks must cover the largest rank count (x --cpus-per-task for threads); points with more ranks x threads
# than the allocation's CPUs run oversubscribed (srun --overcommit) and are marked so. Results go to
# bench/scaling/results (--out DIR), in the directory sbatch was called from.
#   sbatch --nodes=16 --ntasks-per-node=8 --cpus-per-task=16 --exclusive bench/scaling/scaling.slurm \
#     --ranks "8 16 32 64 128" --threads 16 --spacing 0.00384 --steps 500
#SBATCH --job-name=numfrac-scaling
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=1
#SBATCH --hint=nomultithread
#SBATCH --time=01:00:00
#SBATCH --output=numfrac-scaling-%j.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
if command -v module >/dev/null 2>&1; then
  for m in ${MODULES-PrgEnv-gnu cray-mpich cray-hdf5-parallel}; do
    module load "$m" || echo "numfrac: module load $m failed; going on with the environment as it is" >&2
  done
fi
export OMP_PLACES=cores OMP_PROC_BIND=close
point=()
[ -n "${SLURM_ARRAY_TASK_ID:-}" ] && point=(--point "${SLURM_ARRAY_TASK_ID}")
exec bash bench/scaling/run.sh --launcher srun "${point[@]}" "$@"
