#!/usr/bin/env bash
# The job scripts of jobscripts/ submitted to a real one-node Slurm (tools/slurm-local.sh), as ctest runs them:
#
#   batch_test.sh start|stop [NUMFRAC]           the fixture: start the local Slurm / stop it and remove it
#   batch_test.sh single|chain|chain_limit|array NUMFRAC
#                                                one test: submit, wait with squeue (and read the finished
#                                                job's record with sacct --completion), check the outputs
#
# Environment (set by tests/CMakeLists.txt): NUMFRAC_SOURCE_DIR, BATCH_WORK (a directory for the tests'
# runs), NUMFRAC_SLURM_DIR and NUMFRAC_SLURM_PORT (this build's Slurm), BATCH_PYTHON (python3 with h5py).
# Exit 77 (ctest: skipped) only where Slurm is not installed or the tests do not run as root.
set -euo pipefail

mode="${1:?usage: batch_test.sh start|stop|single|chain|chain_limit|scaling|scaling_local|array NUMFRAC}"
numfrac="${2:-${NUMFRAC:-}}"
src="${NUMFRAC_SOURCE_DIR:?}"
work="${BATCH_WORK:?}"
# scaling_local needs no Slurm; every other mode needs this build's.
[ "$mode" = scaling_local ] || : "${NUMFRAC_SLURM_DIR:?}" "${NUMFRAC_SLURM_PORT:?}"
export SLURM_CONF="${NUMFRAC_SLURM_DIR:-}/slurm.conf"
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

# The job completion record of finished job $1 (sacct --completion reads log/jobcomp.txt: there is no
# accounting database), fields $2 (sacct -o), '|'-separated. slurmctld writes it as the job ends.
# An array task (ID_TASK) is recorded under its own job id, which squeue's %A gives.
job_record() {
  local record t=0 job_id
  job_id="$(squeue -h -t all -j "$1" -o %A 2>/dev/null | head -n 1)"
  job_id="${job_id:-$1}"
  while :; do
    record="$(sacct --completion -X -n -P -j "$job_id" -o "$2" 2>/dev/null | head -n 1)"
    [ -n "$record" ] && { echo "$record"; return 0; }
    [ "$t" -lt 20 ] || fail "no job completion record for job $1 after 10 s"
    sleep 0.5
    t=$((t + 1))
  done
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

# The scaling drivers (bench/scaling) on a tiny bar: the notched bar at 0.018 m spacing (1024 spheres; the
# weak points grow it with R: 1985 and 4199 on 2 and 4 ranks), 20 steps per point, so that a point takes seconds. Their timings mean nothing here;
# the test checks the CSV's points and the plots (tests/batch/check_scaling.py).
scaling_args=(--steps 20 --spacing 0.018 --numfrac "$numfrac")
if [ "$mode" = scaling_local ]; then
  # The plain driver, mpiexec on this machine without Slurm: 1, 2 and 4 ranks (oversubscribed where the
  # machine has fewer than 4 cores).
  [ -x "$numfrac" ] || fail "the numfrac executable '$numfrac' is missing"
  rm -rf "${work:?}/${mode:?}"
  mkdir -p "$work/$mode"
  NUMFRAC_PYTHON="$python" bash "${src}/bench/scaling/run.sh" --ranks "1 2 4" --out "$work/$mode/results" \
    "${scaling_args[@]}" >"$work/$mode/run.log" 2>&1 || { cat "$work/$mode/run.log"; fail "bench/scaling/run.sh failed"; }
  "$python" "${src}/tests/batch/check_scaling.py" "$work/$mode/results" mpiexec "$(nproc)" 1 2 4 ||
    { cat "$work/$mode/run.log"; fail "the local scaling driver's results are not as expected"; }
  echo "batch test scaling_local: passed ($work/$mode/results)"
  exit 0
fi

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
cleanup_jobs() { scancel --quiet --name=numfrac,numfrac-chain,numfrac-sweep,numfrac-scaling,reference 2>/dev/null || true; }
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
    record="$(job_record "$id" State,ExitCode)"
    [ "$record" = "COMPLETED|0:0" ] || fail "sacct --completion says '$record' for job $id, squeue '$result'"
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

  chain_limit)
    # The chain forced by Slurm's own time limit: every link has --time=1 and --signal=B:USR1@20, and nothing
    # but slurmctld signals it. slurmctld checks time limits every 30 s and sends a warning signal up to one
    # check early: at its first check once the job is 60 - 20 - 30 = 10 s old, so link 1 is signalled 10 to
    # 40 s after it starts, and each later link about 27 s after (it starts a few seconds after the check that
    # signalled its predecessor). The run must outlast two links whatever the machine's load: its step count
    # is set from a calibration run so that it takes about $limit_seconds on one core, against at most
    # 40 + 27 s in links 1 and 2. The reference (the run never stopped) runs at the same time on the other core.
    limit_spacing=0.01 # 9060 particles
    limit_seconds="${BATCH_CHAIN_LIMIT_SECONDS:-120}"
    signal_offset=20
    calibration_steps=300
    srun --ntasks=1 --cpus-per-task=1 --time=5 --job-name=reference \
      "$numfrac" run "$scene" --out "$dir/calibration" --set "lattice.spacing=$limit_spacing" \
      --steps "$calibration_steps" --quiet --threads 1 >calibration.log 2>&1 ||
      { cat calibration.log; fail "the calibration run failed"; }
    read -r limit_steps snapshot_every < <("$python" - "$dir/calibration/summary.json" "$calibration_steps" "$limit_seconds" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
steps = int(int(sys.argv[2]) * float(sys.argv[3]) / s["timings_seconds"]["loop"]) // 100 * 100
print(steps, max(steps // 6, 1))
PY
    )
    echo "chain_limit: ${limit_steps} steps (about ${limit_seconds} s on one core at the calibrated speed), a snapshot every ${snapshot_every}"
    overrides="lattice.spacing=$limit_spacing output.snapshot_every=$snapshot_every"
    srun --ntasks=1 --cpus-per-task=1 --time=15 --job-name=reference \
      "$numfrac" run "$scene" --out "$dir/reference" --set "lattice.spacing=$limit_spacing" \
      --set "output.snapshot_every=$snapshot_every" --steps "$limit_steps" --quiet --threads 1 >reference.log 2>&1 &
    reference_pid=$!
    # The successors get the same signal through CHAIN_SBATCH_ARGS (chain.slurm passes on the time limit).
    id="$(SCENE="$scene" RUN="$dir/run" OVERRIDES="$overrides" NUMFRAC_ARGS="--steps $limit_steps --quiet" CHAIN_MAX_LINKS=12 \
      CHAIN_SBATCH_ARGS="--signal=B:USR1@$signal_offset" sbatch --parsable --ntasks=1 --cpus-per-task=1 --time=1 \
      --signal=B:USR1@$signal_offset "${src}/jobscripts/chain.slurm")"
    links=()
    while :; do
      links+=("$id")
      result="$(wait_job "$id" 150)"
      log="numfrac-chain-$id.out"
      [ "$result" = "COMPLETED 0:0" ] || { cat "$log"; fail "link ${#links[@]} (job $id) ended '$result'"; }
      # The finished job as the job completion record has it (sacct --completion): state, run time, limit.
      record="$(job_record "$id" State,ExitCode,ElapsedRaw,Timelimit)"
      echo "link ${#links[@]}: job $id, sacct: $record"
      grep -q "run complete after" "$log" && break
      grep -q "SIGUSR1 (time limit near)" "$log" || { cat "$log"; fail "link ${#links[@]} (job $id) ended without Slurm's signal"; }
      grep -q "stopped with status 99" "$log" || { cat "$log"; fail "link ${#links[@]} (job $id): numfrac did not stop with 99"; }
      IFS='|' read -r _ _ elapsed limit <<<"$record"
      [ "$limit" = 1 ] && [ "$elapsed" -lt 60 ] ||
        fail "link ${#links[@]} (job $id) ran ${elapsed} s under a ${limit}-minute limit: expected the signal before the limit"
      id="$(sed -n 's/^numfrac chain: next link \([0-9]*\) .*/\1/p' "$log")"
      [ -n "$id" ] || { cat "$log"; fail "link ${#links[@]} submitted no next link"; }
    done
    wait "$reference_pid" || { cat reference.log; fail "the reference run failed"; }
    check_completed "$dir/reference/summary.json" 1 1
    check_completed "$dir/run/summary.json" 1 1
    [ "${#links[@]}" -ge 3 ] ||
      fail "the run completed after ${#links[@]} link(s), expected at least 3 (two restarts): the machine ran faster than calibrated; raise BATCH_CHAIN_LIMIT_SECONDS (${limit_seconds})"
    "$python" "${src}/tests/batch/compare_runs.py" "$dir/reference" "$dir/run" || fail "the chained run differs from the reference"
    echo "batch test chain_limit: passed (jobs ${links[*]}: $((${#links[@]} - 1)) restarts at Slurm's time-limit signal, the same bits as the run never stopped)"
    ;;

  scaling)
    # bench/scaling/scaling.slurm both ways on 2 tasks, 1 and 2 ranks: one allocation with one srun step per
    # point, and a job array with one point per task (each task collects what is there; the last one the
    # whole CSV). Submitted from the source tree (the script runs bench/scaling/run.sh from the directory
    # sbatch was called in); results and logs go to this test's directory.
    for how in allocation array; do
      array_args=()
      [ "$how" = array ] && array_args=(--array=0-3)
      id="$(cd "$src" && NUMFRAC_PYTHON="$python" sbatch --parsable --ntasks=2 --cpus-per-task=1 --time=10 "${array_args[@]}" \
        --output="$dir/numfrac-scaling-%A-%a.out" bench/scaling/scaling.slurm --ranks "1 2" --out "$dir/$how" "${scaling_args[@]}")"
      tasks=("$id")
      [ "$how" = array ] && tasks=("${id}_0" "${id}_1" "${id}_2" "${id}_3")
      for task in "${tasks[@]}"; do
        result="$(wait_job "$task" 200)"
        [ "$result" = "COMPLETED 0:0" ] || { cat "$dir"/numfrac-scaling-"$id"-*.out; fail "$how job $task ended '$result'"; }
        job_record "$task" State,ExitCode >/dev/null
      done
      # The array's tasks run one after another here (each takes both CPUs): the last collected every point.
      "$python" "${src}/tests/batch/check_scaling.py" "$dir/$how" srun 2 1 2 ||
        { cat "$dir"/numfrac-scaling-"$id"-*.out; fail "the $how results of scaling.slurm are not as expected"; }
      [ "$how" = array ] && for point in 0 1 2 3; do
        grep -q "bench/scaling: .* r=" "$dir/numfrac-scaling-${id}-${point}.out" ||
          fail "array task $point ran no point"
      done
    done
    echo "batch test scaling: passed (scaling.slurm as one allocation and as a job array, 4 points each)"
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
    echo "usage: batch_test.sh start|stop|single|chain|chain_limit|scaling|scaling_local|array" >&2
    exit 2
    ;;
esac
