#!/usr/bin/env bash
# A real one-node Slurm on this machine, for the batch tests and for trying the job scripts (docs/batch.md).
#
#   bash tools/slurm-local.sh start [DIR]    write DIR/slurm.conf for this machine, start munged, slurmctld and
#                                            slurmd, wait until `sinfo` shows the node idle
#   bash tools/slurm-local.sh stop [DIR]     stop the daemons and remove DIR
#   bash tools/slurm-local.sh status [DIR]   the daemons' state and `sinfo`; exit 0 when the node answers
#   bash tools/slurm-local.sh env [DIR]      the line to export so that sbatch, squeue, ... use this Slurm
#
# DIR defaults to $NUMFRAC_SLURM_DIR, else /tmp/numfrac-slurm. Everything (configuration, munge key and socket,
# state, spool, logs) lives in DIR; nothing under /etc is read or written except the system's plugin library.
# The client commands find this Slurm through SLURM_CONF: `eval "$(bash tools/slurm-local.sh env)"`.
# Ports: $NUMFRAC_SLURM_PORT (slurmctld, default 6817) and the next one (slurmd).
# `start` on a running Slurm in DIR only waits for the node; `stop` on a stopped one does nothing: both are
# safe to repeat. Needs root (the daemons run as root, as in a container) and Debian's slurm-wlm and munge.
set -euo pipefail

command_name="${1:-}"
dir="${2:-${NUMFRAC_SLURM_DIR:-/tmp/numfrac-slurm}}"
ctl_port="${NUMFRAC_SLURM_PORT:-6817}"
node_port=$((ctl_port + 1))
wait_seconds="${NUMFRAC_SLURM_WAIT:-60}"
node="$(hostname -s)"

say() { echo "slurm-local: $*"; }
fail() {
  echo "slurm-local: error: $*" >&2
  exit 1
}

pid_alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

require_tools() {
  local missing=()
  for t in munged slurmctld slurmd sinfo sbatch; do
    command -v "$t" >/dev/null || missing+=("$t")
  done
  [ ${#missing[@]} -eq 0 ] || fail "not found: ${missing[*]} (install Debian's slurm-wlm and munge: bash tools/install-deps.sh)"
  [ "$(id -u)" -eq 0 ] || fail "needs root: the daemons run as root here (SlurmUser=root)"
}

# The node as Slurm must see it: slurmd refuses a node configured with more cores or memory than it has.
write_config() {
  local cpus sockets cores_per_socket threads_per_core mem_kib real_mem_mib
  cpus="$(nproc --all)"
  sockets="$(lscpu | awk -F: '/^Socket\(s\)/ {gsub(/ /, "", $2); print $2}')"
  cores_per_socket="$(lscpu | awk -F: '/^Core\(s\) per socket/ {gsub(/ /, "", $2); print $2}')"
  threads_per_core="$(lscpu | awk -F: '/^Thread\(s\) per core/ {gsub(/ /, "", $2); print $2}')"
  # lscpu's socket count can disagree with the CPU count in a VM or container: then describe the node by CPUs.
  local topology="Sockets=${sockets} CoresPerSocket=${cores_per_socket} ThreadsPerCore=${threads_per_core}"
  if [ -z "$sockets" ] || [ -z "$cores_per_socket" ] || [ -z "$threads_per_core" ] ||
    [ $((sockets * cores_per_socket * threads_per_core)) -ne "$cpus" ]; then
    topology=""
  fi
  local mpi_default=none
  if compgen -G "/usr/lib/*/slurm-wlm/mpi_pmix.so" >/dev/null || compgen -G "/usr/lib*/slurm/mpi_pmix.so" >/dev/null; then
    mpi_default=pmix
  fi
  mem_kib="$(awk '/^MemTotal:/ {print $2}' /proc/meminfo)"
  # slurmd measures a little less than MemTotal; 95 % of it is always accepted.
  real_mem_mib=$((mem_kib / 1024 * 95 / 100))

  cat >"$dir/slurm.conf" <<EOF
# One-node Slurm written by tools/slurm-local.sh for ${node}: ${cpus} CPUs, ${real_mem_mib} MiB.
ClusterName=numfrac
SlurmctldHost=${node}(127.0.0.1)
SlurmctldPort=${ctl_port}
SlurmdPort=${node_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=${dir}/munge/munge.socket
CredType=cred/munge
StateSaveLocation=${dir}/state
SlurmdSpoolDir=${dir}/spool
SlurmctldPidFile=${dir}/run/slurmctld.pid
SlurmdPidFile=${dir}/run/slurmd.pid
SlurmctldLogFile=${dir}/log/slurmctld.log
SlurmdLogFile=${dir}/log/slurmd.log
PlugStackConfig=${dir}/plugstack.conf
# No cgroups (a container may not delegate them): processes tracked by their parent ids, tasks bound to cores
# with sched_setaffinity.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
SwitchType=switch/none
# srun starts Open MPI's ranks through PMIx, as Cray's srun does through its own PMI.
MpiDefault=${mpi_default}
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=$((real_mem_mib / cpus))
SchedulerType=sched/backfill
# No accounting database: finished jobs stay visible to squeue/scontrol for MinJobAge seconds and are
# written, one line each with state and exit code, to the job completion file.
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=${dir}/log/jobcomp.txt
MinJobAge=900
# Seconds between the time limit's SIGTERM and SIGKILL.
KillWait=10
InactiveLimit=0
ReturnToService=2
MailProg=/bin/true
NodeName=${node} NodeAddr=127.0.0.1 CPUs=${cpus} ${topology} RealMemory=${real_mem_mib} State=UNKNOWN
PartitionName=local Nodes=${node} Default=YES MaxTime=INFINITE State=UP
EOF
  : >"$dir/plugstack.conf"
}

start_munge() {
  local key="$dir/munge/munge.key"
  if [ ! -s "$key" ]; then
    if command -v mungekey >/dev/null; then
      mungekey --create --keyfile="$key"
    else
      dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
    fi
    chmod 0400 "$key"
  fi
  if ! pid_alive "$dir/run/munged.pid"; then
    munged --force --socket="$dir/munge/munge.socket" --key-file="$key" --pid-file="$dir/run/munged.pid" \
      --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" ||
      fail "munged did not start; see $dir/log/munged.log"
  fi
}

start() {
  require_tools
  if pid_alive "$dir/run/slurmctld.pid" && pid_alive "$dir/run/slurmd.pid"; then
    say "already running in $dir"
  else
    mkdir -p "$dir"/{munge,state,spool,run,log}
    chmod 0700 "$dir" "$dir/munge"
    write_config
    start_munge
    export SLURM_CONF="$dir/slurm.conf"
    # -i: ignore the state of an earlier run left in DIR (a fresh cluster each time).
    pid_alive "$dir/run/slurmctld.pid" || slurmctld -i || fail "slurmctld did not start; see $dir/log/slurmctld.log"
    pid_alive "$dir/run/slurmd.pid" || slurmd -N "$node" || fail "slurmd did not start; see $dir/log/slurmd.log"
  fi
  export SLURM_CONF="$dir/slurm.conf"
  local waited=0 state=""
  while [ "$waited" -lt "$wait_seconds" ]; do
    state="$(sinfo -h -n "$node" -o %T 2>/dev/null || true)"
    case "$state" in
      idle | mixed | allocated) break ;;
    esac
    sleep 1
    waited=$((waited + 1))
  done
  case "$state" in
    idle | mixed | allocated) ;;
    *) fail "node ${node} not idle after ${wait_seconds} s (sinfo says '${state:-no answer}'); see $dir/log/slurmctld.log and $dir/log/slurmd.log" ;;
  esac
  say "node ${node} is ${state} (${dir}); use it with: export SLURM_CONF=${dir}/slurm.conf"
}

stop_daemon() {  # name pidfile
  local pid
  pid_alive "$2" || return 0
  pid="$(cat "$2")"
  kill "$pid" 2>/dev/null || true
  for _ in $(seq 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.2
  done
  say "$1 ($pid) did not stop on SIGTERM; killing it"
  kill -9 "$pid" 2>/dev/null || true
}

stop() {
  if [ ! -d "$dir" ]; then
    say "nothing to stop in $dir"
    return 0
  fi
  # Jobs first, so that no job step outlives its slurmd.
  if pid_alive "$dir/run/slurmctld.pid"; then
    SLURM_CONF="$dir/slurm.conf" scancel --full --quiet --user=root 2>/dev/null || true
  fi
  stop_daemon slurmd "$dir/run/slurmd.pid"
  stop_daemon slurmctld "$dir/run/slurmctld.pid"
  stop_daemon munged "$dir/run/munged.pid"
  # Only a directory this script made (it holds slurm.conf written above) is removed.
  if [ -f "$dir/slurm.conf" ] && grep -q 'tools/slurm-local.sh' "$dir/slurm.conf"; then
    rm -rf "$dir"
  fi
  say "stopped ($dir)"
}

status() {
  local ok=0
  for d in munged slurmctld slurmd; do
    if pid_alive "$dir/run/$d.pid"; then
      say "$d running (pid $(cat "$dir/run/$d.pid"))"
    else
      say "$d not running"
      ok=1
    fi
  done
  if [ "$ok" -eq 0 ]; then
    SLURM_CONF="$dir/slurm.conf" sinfo || ok=1
  fi
  return "$ok"
}

case "$command_name" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  env) echo "export SLURM_CONF=$dir/slurm.conf" ;;
  *)
    echo "usage: bash tools/slurm-local.sh start|stop|status|env [DIR]" >&2
    exit 2
    ;;
esac
