#!/usr/bin/env bash
# The job scripts of jobscripts/ submitted to a real one-node Slurm (tools/slurm-local.sh), as ctest runs them:
#
#   batch_test.sh start|stop [NUMFRAC]           the fixture: start the local Slurm / stop it and remove it
#   batch_test.sh single|chain|array NUMFRAC     one test: submit, wait with squeue, check the outputs
#
# Environment (set by tests/CMakeLists.txt): NUMFRAC_SOURCE_DIR, BATCH_WORK (a directory for the tests'
# runs), NUMFRAC_SLURM_DIR and NUMFRAC_SLURM_PORT (this build's Slurm), BATCH_PYTHON (python3 with h5py).
# Exit 77 (ctest: skipped) only where Slurm is not installed or the tests do not run as root.
set -euo pipefail

mode="${1:?usage: batch_test.sh start|stop|single|chain|array NUMFRAC}"
numfrac="${2:-${NUMFRAC:-}}"
src="${NUMFRAC_SOURCE_DIR:?}"
work="${BATCH_WORK:?}"
export SLURM_CONF="${NUMFRAC_SLURM_DIR:?}/slurm.conf"
# Open MPI under srun (PMIx) as root.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_pml=ob1
# Ranks waiting for messages give up their core (the machine may run other tests beside these).
export OMPI_MCA_mpi_yield_when_idle=1 OMP_WAIT_POLICY=PASSIVE

# The test scene: the disc thrown at a wall (scenes/impact_disc_2d.toml) with 0.04 m spacing, 562 particles,
# cracking on the wall from step ~1375: about a second for 1500 steps, so that every test takes seconds.
scene="${src}/scenes/impact_disc_2d.toml"
spacing=0.04
python="${BATCH_PYTHON:-python3}"

fail() {
  echo "batch test ${mode}: FAILED: $*" >&2
  exit 1
}

rows() { if [ -f "$1" ]; then wc -l <"$1"; else echo 0; fi; }

job_state() { squeue -h -t all -j "$1" -o %T 2>/dev/null || true; }

# Wait until job $1 has finished (squeue keeps finished jobs for MinJobAge); print its state and exit code.
wait_job() {
  local id="$1" limit="${2:-240}" t=0 state
  while :; do
    state="$(job_state "$id")"
    case "$state" in
      COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | PREEMPTED | BOOT_FAIL | DEADLINE) break ;;
    esac
    [ "$t" -lt "$limit" ] || fail "job $id still '${state}' after ${limit} s"
    sleep 1
    t=$((t + 1))
  done
  echo "${state} $(scontrol show job -o "$id" | tr ' ' '\n' | sed -n 's/^ExitCode=//p')"
}

wait_running() {
  local id="$1" t=0 state
  while :; do
    state="$(job_state "$id")"
    [ "$state" = RUNNING ] && return 0
    case "$state" in PENDING | CONFIGURING) ;; *) fail "job $id is '${state}', expected it to run" ;; esac
    [ "$t" -lt 120 ] || fail "job $id did not start within 120 s"
    sleep 0.5
    t=$((t + 1))
  done
}

check_completed() {  # summary.json ranks threads
  "$python" - "$@" <<'PY' || fail "$1 is not a completed run of the expected shape"
import json, sys
s = json.load(open(sys.argv[1]))
want = {"status": "completed", "ranks": int(sys.argv[2]), "threads": int(sys.argv[3])}
bad = {k: (s.get(k), v) for k, v in want.items() if s.get(k) != v}
if bad:
    sys.exit(f"{sys.argv[1]}: (found, expected) {bad}")
PY
}

for t in sbatch slurmctld slurmd munged; do
  command -v "$t" >/dev/null ||
    { echo "batch tests skipped: $t not found (install slurm-wlm and munge: bash tools/install-deps.sh)"; exit 77; }
done
[ "$(id -u)" -eq 0 ] || { echo "batch tests skipped: the local Slurm runs its daemons as root"; exit 77; }

case "$mode" in
  start)
    bash "${src}/tools/slurm-local.sh" stop "${NUMFRAC_SLURM_DIR}" >/dev/null
    rm -rf "$work"
    exec bash "${src}/tools/slurm-local.sh" start "${NUMFRAC_SLURM_DIR}"
    ;;
  stop)
    exec bash "${src}/tools/slurm-local.sh" stop "${NUMFRAC_SLURM_DIR}"
    ;;
esac

# A test that fails leaves no job behind to hold the node: its jobs (by name) are cancelled on exit.
cleanup_jobs() { scancel --quiet --name=numfrac,numfrac-chain,numfrac-sweep,reference 2>/dev/null || true; }
trap cleanup_jobs EXIT

[ -x "$numfrac" ] || fail "the numfrac executable '$numfrac' is missing"
mkdir -p "$work"
dir="$work/$mode"
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir"
# The jobs inherit this environment (sbatch's default --export=ALL): NUMFRAC, SCENE, ... below.
export NUMFRAC="$numfrac"

case "$mode" in
  single)
    # run.slurm on 2 ranks x 1 thread: srun's binding gives each rank its own core.
    id="$(SCENE="$scene" OUT="$dir/run" NUMFRAC_ARGS="--steps 300 --set lattice.spacing=$spacing --quiet" \
      sbatch --parsable --ntasks=2 --ntasks-per-node=2 --cpus-per-task=1 --time=5 "${src}/jobscripts/run.slurm")"
    result="$(wait_job "$id")"
    echo "job $id: $result"
    [ "$result" = "COMPLETED 0:0" ] || { cat "numfrac-$id.out"; fail "job $id ended '$result', expected 'COMPLETED 0:0'"; }
    grep -q "2 ranks x 1 threads" "numfrac-$id.out" || fail "numfrac-$id.out does not report 2 ranks x 1 thread"
    grep -q "run complete" "numfrac-$id.out" || fail "numfrac-$id.out does not report the run complete"
    check_completed "$dir/run/summary.json" 2 1
    [ -s "$dir/run/snapshots.h5" ] || fail "no snapshots.h5 in $dir/run"
    echo "batch test single: passed (job $id, 2 ranks x 1 thread, $dir/run)"
    ;;

  chain)
    # A longer run (2267 particles, 30000 steps: about 5 s on 2 idle cores), so that each link is still running
    # when its signal comes however fast the machine.
    chain_spacing=0.02
    chain_steps=30000
    # The reference: the same run never stopped, as one job step on the same 2 ranks.
    srun --ntasks=2 --cpus-per-task=1 --time=5 --job-name=reference \
      "$numfrac" run "$scene" --out "$dir/reference" --set "lattice.spacing=$chain_spacing" --steps "$chain_steps" \
      --quiet --threads 1 >reference.log 2>&1 ||
      { cat reference.log; fail "the reference run failed"; }
    check_completed "$dir/reference/summary.json" 2 1

    # The chain. Its links 1 and 2 get SIGUSR1 from `scancel --batch --signal=USR1`, which is how Slurm delivers
    # `#SBATCH --signal=B:USR1@N` at N seconds before the time limit (to the batch shell, not to the job
    # step): the script must forward it to numfrac, see the exit status 99 and submit link 2 and then 3. Sent
    # here once numfrac has written diagnostics rows past the link's first step instead of at a time limit,
    # so that the test does not wait out Slurm's one-minute granularity of time limits and warning signals.
    # The links' own --signal=B:USR1@300 of the script would come 5 minutes into their 10-minute limit: never
    # here. (A time limit at or below the signal's offset sends it at once, at Slurm's next check.)
    id="$(SCENE="$scene" RUN="$dir/run" OVERRIDES="lattice.spacing=$chain_spacing" NUMFRAC_ARGS="--steps $chain_steps --quiet" CHAIN_MAX_LINKS=5 \
      sbatch --parsable --ntasks=2 --ntasks-per-node=2 --cpus-per-task=1 --time=10 "${src}/jobscripts/chain.slurm")"
    links=("$id")
    for link in 1 2; do
      wait_running "$id"
      rows_at_start=$(rows "$dir/run/diagnostics.csv")
      t=0
      until [ "$(rows "$dir/run/diagnostics.csv")" -ge $((rows_at_start + 3)) ]; do
        [ "$(job_state "$id")" = RUNNING ] || { cat "numfrac-chain-$id.out"; fail "link $link (job $id) ended before its signal"; }
        [ "$t" -lt 600 ] || fail "link $link (job $id): numfrac makes no progress"
        sleep 0.2
        t=$((t + 1))
      done
      scancel --batch --signal=USR1 "$id"
      result="$(wait_job "$id")"
      [ "$result" = "COMPLETED 0:0" ] || { cat "numfrac-chain-$id.out"; fail "link $link (job $id) ended '$result'"; }
      grep -q "stopped with status 99" "numfrac-chain-$id.out" ||
        { cat "numfrac-chain-$id.out"; fail "link $link (job $id): numfrac did not stop with 99 after SIGUSR1"; }
      id="$(sed -n 's/^numfrac chain: next link \([0-9]*\) .*/\1/p' "numfrac-chain-$id.out")"
      [ -n "$id" ] || fail "link $link submitted no next link"
      links+=("$id")
    done
    result="$(wait_job "$id")"
    [ "$result" = "COMPLETED 0:0" ] || { cat "numfrac-chain-$id.out"; fail "link 3 (job $id) ended '$result'"; }
    grep -q "run complete after 3 link(s)" "numfrac-chain-$id.out" ||
      { cat "numfrac-chain-$id.out"; fail "link 3 (job $id) does not report the run complete after 3 links"; }
    grep -q "restart from .*checkpoint_" "numfrac-chain-$id.out" || fail "link 3 did not restart from a checkpoint"
    sleep 2
    [ -z "$(squeue -h -t pending,running -n numfrac-chain -o %i)" ] || fail "a link is still queued after the run completed"
    check_completed "$dir/run/summary.json" 2 1
    "$python" "${src}/tests/batch/compare_runs.py" "$dir/reference" "$dir/run" || fail "the chained run differs from the reference"
    echo "batch test chain: passed (jobs ${links[*]}: two restarts, the same bits as the run never stopped)"
    ;;

  array)
    # Two tensile strengths x two seeds: four tasks, one output directory each.
    id="$(SCENE="$scene" OUT="$dir/sweep" NUMFRAC_ARGS="--steps 1500 --set lattice.spacing=$spacing --quiet" \
      SWEEP_A="materials.rock.tensile_strength=4e6,6e6" SWEEP_B="fracture.seed=1,2" \
      sbatch --parsable --array=0-3 --time=5 "${src}/jobscripts/array.slurm")"
    for task in 0 1 2 3; do
      result="$(wait_job "${id}_${task}")"
      [ "$result" = "COMPLETED 0:0" ] || { cat numfrac-sweep-"${id}_${task}".out; fail "task $task ended '$result'"; }
    done
    expected=("0_materials.rock.tensile_strength=4e6_fracture.seed=1" "1_materials.rock.tensile_strength=6e6_fracture.seed=1"
      "2_materials.rock.tensile_strength=4e6_fracture.seed=2" "3_materials.rock.tensile_strength=6e6_fracture.seed=2")
    for name in "${expected[@]}"; do
      check_completed "$dir/sweep/$name/summary.json" 1 1
    done
    [ "$(find "$dir/sweep" -mindepth 1 -maxdepth 1 -type d | wc -l)" -eq 4 ] || fail "expected exactly 4 run directories in $dir/sweep"
    # Each run took its own parameters: strength and seed change which bonds break, so the four runs differ in
    # the bonds broken or the energy they released.
    "$python" - "$dir/sweep" "${expected[@]}" <<'PY' || fail "the sweep's runs are not four different runs"
import json, sys
root, names = sys.argv[1], sys.argv[2:]
outcomes = {}
for n in names:
    s = json.load(open(f"{root}/{n}/summary.json"))
    outcomes[n] = (s["bonds_broken"], s["energy"]["broken_bonds_energy"])
    print(f"{n}: {outcomes[n][0]} bonds broken, {outcomes[n][1]:.6g} J released")
if len(set(outcomes.values())) != len(names):
    sys.exit("two runs of the sweep ended alike")
PY
    echo "batch test array: passed (array job $id, 4 tasks)"
    ;;
  *)
    echo "usage: batch_test.sh start|stop|single|chain|array" >&2
    exit 2
    ;;
esac
