# slurm_lib.sh — a private one-node Slurm for a test, sourced by test_slurm.sh.
#   slurm_start DIR   start munged, slurmctld and slurmd, all under DIR: their
#                     own munge key and socket, state, spool, pid and log files,
#                     ports from the private range, cluster "prshtest"; it never
#                     meets a system Slurm (SLURM_CONF points at DIR/slurm.conf)
#   slurm_stop        stop exactly the three daemons slurm_start started
# Needs root (slurmd runs jobs as their users) and Debian's slurm-wlm + munge.
slurm_pids=""
slurm_start() {
  d=$1
  mkdir -p "$d/munge" "$d/state" "$d/spool" "$d/log"
  chmod 700 "$d/munge"
  head -c 1024 /dev/urandom >"$d/munge/munge.key" && chmod 400 "$d/munge/munge.key"
  munged --force --socket="$d/munge/munge.socket" --key-file="$d/munge/munge.key" --pid-file="$d/munge/munged.pid" \
    --log-file="$d/log/munged.log" --seed-file="$d/munge/munged.seed" || return 1
  slurm_wait_file "$d/munge/munged.pid" 10 || return 1
  slurm_pids="$(cat "$d/munge/munged.pid")"
  # two free ports above 20000 (the ephemeral range starts at 32768)
  base=$((20000 + $$ % 10000))
  while ss -ltn 2>/dev/null | grep -q ":$base \|:$((base + 1)) "; do base=$((base + 2)); done
  cpus=$(nproc)
  cat >"$d/slurm.conf" <<CONF
ClusterName=prshtest
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$base
SlurmdPort=$((base + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=prshtest0 NodeHostname=$(hostname -s) NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=prshtest0 Default=YES MaxTime=10 State=UP OverSubscribe=NO
CONF
  export SLURM_CONF="$d/slurm.conf"
  slurmctld -D -i -f "$SLURM_CONF" >"$d/log/slurmctld.stdout" 2>&1 &
  slurm_pids="$slurm_pids $!"
  slurmd -D -N prshtest0 -f "$SLURM_CONF" >"$d/log/slurmd.stdout" 2>&1 &
  slurm_pids="$slurm_pids $!"
  # up when the node is idle
  for _ in $(seq 1 150); do
    st=$(sinfo -h -n prshtest0 -o %t 2>/dev/null)
    case $st in idle*|mix*|alloc*) return 0 ;; esac
    sleep 0.2
  done
  echo "slurm did not come up (node state '$st'); logs:" >&2
  tail -n 20 "$d"/log/*.log >&2
  return 1
}
slurm_wait_file() { for _ in $(seq 1 $(($2 * 10))); do [ -s "$1" ] && return 0; sleep 0.1; done; return 1; }
slurm_stop() {
  for p in $slurm_pids; do kill "$p" 2>/dev/null; done
  for p in $slurm_pids; do
    for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
  slurm_pids=""
}
