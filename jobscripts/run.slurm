#!/bin/bash
# numfrac production run on a Cray-like Slurm system: R ranks x T OpenMP threads, bound to cores.
#
#   sbatch [--account=... --partition=...] jobscripts/run.slurm
#   SCENE=scenes/my.toml OUT=out/my-run sbatch jobscripts/run.slurm
#   sbatch --nodes=4 --ntasks-per-node=8 --cpus-per-task=16 jobscripts/run.slurm     # 32 ranks x 16 threads
#
# Parameters (environment variables, with defaults; sbatch passes the submitting shell's environment on):
#   SCENE         scene file                                    (scenes/default.toml)
#   OUT           output directory                              (out/<job name>-<job id>)
#   NUMFRAC       the numfrac executable                        (numfrac, from PATH)
#   NUMFRAC_ARGS  more `numfrac run` options, e.g. "--steps 1000 --set fracture.seed=3"
#   MODULES       Cray modules to load where `module` exists    (PrgEnv-gnu cray-mpich cray-hdf5-parallel)
#
# Ranks x threads: any; the results are bit-identical for every combination (docs/parallel.md). The defaults
# are one rank per node with a thread per core (128: a 2 x 64-core node; set --cpus-per-task to yours). On
# nodes with several NUMA domains one rank per domain keeps memory local.
#
# Time limit: --signal=TERM@120 makes Slurm send SIGTERM to the job step 120 s before the limit. numfrac
# stops after the current step, writes a checkpoint, a final snapshot and summary.json, and exits with 143.
# jobscripts/chain.slurm goes on from that checkpoint in a next job.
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
threads="${SLURM_CPUS_PER_TASK:-1}"

# Cray programming environment: the compiler, MPI and parallel HDF5 numfrac was built with. Skipped where
# there is no `module` command (a workstation, the local test Slurm); set MODULES="" to load none.
if command -v module >/dev/null 2>&1; then
  for m in ${MODULES-PrgEnv-gnu cray-mpich cray-hdf5-parallel}; do
    module load "$m" || echo "numfrac: module load $m failed; going on with the environment as it is" >&2
  done
fi

# One thread per core, threads of a rank on consecutive cores (they share bonds, so caches and memory).
export OMP_NUM_THREADS="${threads}"
export OMP_PLACES=cores
export OMP_PROC_BIND=close
# Slurm 22.05 and later no longer pass the batch job's --cpus-per-task on to srun; without this each rank
# would be bound to a single core.
export SRUN_CPUS_PER_TASK="${threads}"

echo "numfrac job ${SLURM_JOB_ID:-local} on $(hostname): scene ${SCENE}, output ${OUT}, ${SLURM_NTASKS:-1} ranks x ${threads} threads"

status=0
# shellcheck disable=SC2086  # NUMFRAC_ARGS is a list of options
srun --cpu-bind=cores "${NUMFRAC}" run "${SCENE}" --out "${OUT}" --threads "${threads}" ${NUMFRAC_ARGS:-} || status=$?

case "${status}" in
  0) echo "numfrac: run complete; output in ${OUT}" ;;
  143) echo "numfrac: stopped by SIGTERM (time limit near); checkpoint, final snapshot and summary in ${OUT}" ;;
  *) echo "numfrac: exited with status ${status}; see the messages above" ;;
esac
exit "${status}"
