#!/usr/bin/env bash
# A private single-node Slurm cluster for tests and for trying the Slurm engine on one machine.
#
#   scripts/slurm-cluster.sh start DIR   # writes DIR/slurm.conf, starts munged, slurmctld, slurmd
#   scripts/slurm-cluster.sh stop DIR    # scontrol shutdown (and munged, if this script started it)
#
# Clients and daemons read DIR/slurm.conf through SLURM_CONF, so a machine's own cluster (if any)
# is left alone: `export SLURM_CONF=DIR/slurm.conf` before sbatch/squeue. Needs root and
# Debian's `slurm-wlm` and `munge` (scripts/setup-slurm.sh installs them). Exit 3 when a needed
# command is missing, so callers can tell "cannot run here" from a failure.
set -euo pipefail
cmd=${1:-}
dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }
for tool in slurmctld slurmd scontrol sinfo munged munge; do
  command -v "$tool" > /dev/null || { echo "slurm-cluster: '$tool' is not installed" >&2; exit 3; }
done
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
export SLURM_CONF=$dir/slurm.conf

start_munge() {
  if munge -n 2> /dev/null | unmunge > /dev/null 2>&1; then
    return # a munged is already serving this machine
  fi
  if [ ! -f /etc/munge/munge.key ]; then
    mungekey -c > /dev/null 2>&1 || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2> /dev/null
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge
  su -s /bin/sh munge -c munged
  touch "$dir/munged.ours"
  for _ in $(seq 50); do
    munge -n 2> /dev/null | unmunge > /dev/null 2>&1 && return
    sleep 0.1
  done
  echo "slurm-cluster: munged did not come up" >&2
  exit 1
}

case "$cmd" in
  start)
    start_munge
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(( $(free -m | awk '/^Mem:/ {print $2}') * 9 / 10 ))
    mkdir -p "$dir/state" "$dir/spool" "$dir/log"
    cat > "$SLURM_CONF" << CONF
ClusterName=landmark
SlurmctldHost=$host
SlurmUser=root
SlurmctldPort=$(( 6817 + ($$ % 500) * 2 ))
SlurmdPort=$(( 6818 + ($$ % 500) * 2 ))
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1
MinJobAge=300
KillWait=5
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld
    slurmd
    for _ in $(seq 100); do
      if sinfo -h -o %T 2> /dev/null | grep -q idle; then
        echo "slurm-cluster: up ($host, $cpus CPUs; SLURM_CONF=$SLURM_CONF)"
        exit 0
      fi
      sleep 0.2
    done
    echo "slurm-cluster: the node did not become idle; see $dir/log" >&2
    exit 1
    ;;
  stop)
    scontrol shutdown > /dev/null 2>&1 || true
    for _ in $(seq 50); do
      pgrep -f "slurmctld|slurmd" > /dev/null || break
      sleep 0.2
    done
    if [ -f "$dir/munged.ours" ]; then
      pkill -x munged || true
      rm -f "$dir/munged.ours"
    fi
    ;;
  *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac
