#!/bin/bash
# numfrac production run on a Cray-like Slurm system: one rank per node, OpenMP threads on the node's cores.
#
#   sbatch [--account=... --partition=...] jobscripts/run.slurm
#   SCENE=scenes/my.toml OUT=out/my-run sbatch --export=ALL jobscripts/run.slurm
#
# Parameters (environment variables, with defaults):
#   SCENE    scene file                          (scenes/default.toml)
#   OUT      output directory                    (out/<job name>-<job id>)
#   NUMFRAC  the numfrac executable              (numfrac, from PATH)
#
# Ranks x threads: any. The defaults are one rank per node with a thread per core; on nodes with several
# NUMA domains one rank per domain is usually faster, e.g. for 2 x 64-core nodes with 8 domains:
#   sbatch --nodes=4 --ntasks-per-node=8 --cpus-per-task=16 jobscripts/run.slurm
# Results are bit-identical for any ranks x threads (docs/parallel.md).
#
# Time limit: --signal=TERM@120 makes Slurm send SIGTERM to the job step 120 s before the limit. numfrac
# stops cleanly on SIGTERM after the current step, writes a final snapshot and summary.json, and exits
# with 143.
#SBATCH --job-name=numfrac
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=128
#SBATCH --hint=nomultithread
#SBATCH --time=01:00:00
#SBATCH --signal=TERM@120
#SBATCH --output=numfrac-%j.out

set -euo pipefail

SCENE="${SCENE:-scenes/default.toml}"
OUT="${OUT:-out/${SLURM_JOB_NAME:-numfrac}-${SLURM_JOB_ID:-local}}"
NUMFRAC="${NUMFRAC:-numfrac}"

export OMP_NUM_THREADS="${SLURM_CPUS_PER_TASK}"
export OMP_PLACES=cores
export OMP_PROC_BIND=close
# Slurm 22.05 and later no longer pass the batch job's --cpus-per-task on to srun; without this the rank
# would be bound to a single core.
export SRUN_CPUS_PER_TASK="${SLURM_CPUS_PER_TASK}"

echo "numfrac job ${SLURM_JOB_ID:-local} on $(hostname): scene ${SCENE}, output ${OUT}, ${SLURM_NTASKS:-1} ranks x ${OMP_NUM_THREADS} threads"

status=0
srun --cpu-bind=cores "${NUMFRAC}" run "${SCENE}" --out "${OUT}" --threads "${SLURM_CPUS_PER_TASK}" || status=$?

case "${status}" in
  0) echo "numfrac: run complete; output in ${OUT}" ;;
  143) echo "numfrac: stopped by SIGTERM (time limit near); final snapshot and summary in ${OUT}" ;;
  *) echo "numfrac: exited with status ${status}; see the messages above" ;;
esac
exit "${status}"
