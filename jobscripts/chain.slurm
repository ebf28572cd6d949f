#!/bin/bash
# numfrac run longer than one job's time limit: a chain of jobs, each going on from the newest checkpoint.
#
#   SCENE=scenes/my.toml RUN=$SCRATCH/my-run sbatch --time=12:00:00 jobscripts/chain.slurm
#
# --signal=B:USR1@300 makes Slurm send SIGUSR1 to this batch script 300 s before the time limit (Slurm may
# send it up to 30 s earlier, at its first 30-s check with under 330 s left; a --time at or below 5 minutes gets
# it at once, so keep --time well above; give --signal in CHAIN_SBATCH_ARGS too where it differs). The script forwards it to numfrac (through srun), which finishes its step,
# writes a checkpoint, a snapshot and summary.json, and exits with 99. The script then submits the next link
# of the chain, --dependency=afterany on this job, with the same resources and RUN; the next link restarts
# from the newest checkpoint in RUN/checkpoints. The chain ends when numfrac completes the run (exit 0), fails
# (any other status: no successor), or after CHAIN_MAX_LINKS links.
#
# Parameters (environment variables, with defaults; they are handed on to every link):
#   SCENE         scene file of the first link                        (scenes/default.toml)
#   RUN           the chain's run directory                           (out/<job name>-<first job id>)
#   NUMFRAC       the numfrac executable                              (numfrac, from PATH)
#   OVERRIDES     scene overrides of the first link, "key=value ..."  (none; a restart keeps them)
#   NUMFRAC_ARGS  more `numfrac run` options for every link, e.g. "--checkpoint-seconds 3600 --quiet"
#   CHAIN_MAX_LINKS       the most jobs in the chain                  (20)
#   CHAIN_SBATCH_ARGS     more sbatch options for the next links, e.g. "--account=P --qos=normal"
#   MODULES       Cray modules to load where `module` exists          (PrgEnv-gnu cray-mpich cray-hdf5-parallel)
# Nodes, tasks (per node), CPUs per task, time limit, partition and account of this job are passed on to the next link
# (so options given on the first sbatch's command line stay); other command-line options go in
# CHAIN_SBATCH_ARGS. Each link writes its own log, numfrac-chain-<job id>.out.
#SBATCH --job-name=numfrac-chain
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=128
#SBATCH --hint=nomultithread
#SBATCH --time=12:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --output=numfrac-chain-%j.out

set -euo pipefail

SCENE="${SCENE:-scenes/default.toml}"
RUN="${RUN:-out/${SLURM_JOB_NAME:-numfrac-chain}-${SLURM_JOB_ID:-local}}"
NUMFRAC="${NUMFRAC:-numfrac}"
CHAIN_LINK="${CHAIN_LINK:-1}"
CHAIN_MAX_LINKS="${CHAIN_MAX_LINKS:-20}"
threads="${SLURM_CPUS_PER_TASK:-1}"

if command -v module >/dev/null 2>&1; then
  for m in ${MODULES-PrgEnv-gnu cray-mpich cray-hdf5-parallel}; do
    module load "$m" || echo "numfrac: module load $m failed; going on with the environment as it is" >&2
  done
fi
export OMP_NUM_THREADS="${threads}" OMP_PLACES=cores OMP_PROC_BIND=close
export SRUN_CPUS_PER_TASK="${threads}"

newest_checkpoint() {  # the names hold the step zero-padded to 12 digits, so they sort by step
  [ -d "${RUN}/checkpoints" ] || return 0
  find "${RUN}/checkpoints" -maxdepth 1 -name 'checkpoint_*.h5' | sort | tail -n 1
}

# A link started after the run completed (a duplicate successor) has nothing to do.
if [ -f "${RUN}/summary.json" ] && grep -q '"status": *"completed"' "${RUN}/summary.json"; then
  echo "numfrac chain: ${RUN} is complete; nothing to do"
  exit 0
fi

start_checkpoint="$(newest_checkpoint)"
run_args=()
if [ -n "${start_checkpoint}" ]; then
  run_args=(--restart "${start_checkpoint}")
  echo "numfrac chain link ${CHAIN_LINK} (job ${SLURM_JOB_ID:-local}): restart from ${start_checkpoint}"
else
  run_args=("${SCENE}" --out "${RUN}")
  for kv in ${OVERRIDES:-}; do run_args+=(--set "${kv}"); done
  echo "numfrac chain link ${CHAIN_LINK} (job ${SLURM_JOB_ID:-local}): start ${SCENE} into ${RUN}"
fi
echo "  ${SLURM_NTASKS:-1} ranks x ${threads} threads on $(hostname)"

# numfrac runs in the background so that this shell can take the signal (bash runs a trap only between
# commands, and `wait` is interrupted by one) and hand it on: srun forwards SIGUSR1 to every rank.
forwarded=no
child=""
trap 'forwarded=yes; echo "numfrac chain: SIGUSR1 (time limit near): asking numfrac to checkpoint"; kill -USR1 "${child}" 2>/dev/null || true' USR1
trap 'forwarded=yes; kill -TERM "${child}" 2>/dev/null || true' TERM
# shellcheck disable=SC2086  # NUMFRAC_ARGS is a list of options
srun --cpu-bind=cores "${NUMFRAC}" run "${run_args[@]}" --threads "${threads}" ${NUMFRAC_ARGS:-} &
child=$!
status=0
wait "${child}" || status=$?
# A trap interrupts `wait` (status 128 + signal) while numfrac still runs: wait again for its own status.
while [ "${forwarded}" = yes ]; do
  forwarded=no
  status=0
  wait "${child}" || status=$?
done
trap - USR1 TERM

case "${status}" in
  0)
    echo "numfrac chain: run complete after ${CHAIN_LINK} link(s); output in ${RUN}"
    exit 0
    ;;
  99 | 143) ;; # checkpoint written: go on in a next job
  *)
    echo "numfrac chain: numfrac exited with status ${status}; the chain stops here (see the messages above)"
    exit "${status}"
    ;;
esac

end_checkpoint="$(newest_checkpoint)"
echo "numfrac chain: stopped with status ${status}, newest checkpoint ${end_checkpoint:-none}"
if [ -z "${end_checkpoint}" ] || [ "${end_checkpoint}" = "${start_checkpoint}" ]; then
  echo "numfrac chain: no new checkpoint in this link; the chain stops here (raise the time limit)"
  exit 1
fi
if [ "${CHAIN_LINK}" -ge "${CHAIN_MAX_LINKS}" ]; then
  echo "numfrac chain: CHAIN_MAX_LINKS=${CHAIN_MAX_LINKS} links done; the chain stops here; resubmit to go on"
  exit 1
fi
if [ -z "${SLURM_JOB_ID:-}" ]; then
  echo "numfrac chain: not a Slurm job; restart with: RUN=${RUN} bash $0"
  exit 0
fi

# This job's script, resources and time limit, for the next link.
script="$(scontrol show job -o "${SLURM_JOB_ID}" | tr ' ' '\n' | sed -n 's/^Command=//p')"
time_limit="$(squeue -h -j "${SLURM_JOB_ID}" -o %l)"
next_args=(--parsable --dependency="afterany:${SLURM_JOB_ID}" --job-name="${SLURM_JOB_NAME}"
  --nodes="${SLURM_JOB_NUM_NODES}" --ntasks="${SLURM_NTASKS}" --cpus-per-task="${threads}"
  --time="${time_limit}" --partition="${SLURM_JOB_PARTITION}")
if [ -n "${SLURM_NTASKS_PER_NODE:-}" ]; then next_args+=(--ntasks-per-node="${SLURM_NTASKS_PER_NODE}"); fi
if [ -n "${SLURM_JOB_ACCOUNT:-}" ]; then next_args+=(--account="${SLURM_JOB_ACCOUNT}"); fi
# shellcheck disable=SC2206  # CHAIN_SBATCH_ARGS is a list of options
next_args+=(${CHAIN_SBATCH_ARGS:-})
# RUN as an absolute path: the next link may start in another directory.
case "${RUN}" in /*) ;; *) RUN="${SLURM_SUBMIT_DIR:-$PWD}/${RUN}" ;; esac
next_job="$(cd "${SLURM_SUBMIT_DIR:-$PWD}" &&
  RUN="${RUN}" CHAIN_LINK=$((CHAIN_LINK + 1)) sbatch "${next_args[@]}" --export=ALL "${script}")"
echo "numfrac chain: next link ${next_job} (after this job) restarts from ${end_checkpoint}"
exit 0
