#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests/integration/slurm.rs (and by hand).
#
#   tests/slurm/cluster.sh start DIR          # munged, slurmctld, slurmd; returns once the node is idle
#   tests/slurm/cluster.sh run DIR sbatch ... # a command in the cluster's network, SLURM_CONF set
#   tests/slurm/cluster.sh stop DIR           # cancels the jobs, stops exactly the daemons of DIR
#
# Everything lives under DIR: slurm.conf, a munge key of its own, munge's socket, Slurm's state,
# spool, logs and the daemons' pid files; nothing under /etc, /run or /var is written. Debian's
# `slurm-wlm` and `munge` (`make slurm-deps`), run as root without systemd: munged as the munge
# user, slurmctld and slurmd as root. Loopback only: the Slurm daemons and every command given to
# `run` (so the jobs too) live in a network namespace of their own (DIR/netns) that has nothing but
# its loopback interface; the node is `hostname -s` at 127.0.0.1, ports SLURM_CTLD_PORT (16817)
# and SLURMD_PORT (16818). Each wait is bounded (START_TIMEOUT seconds, 60 by default).
set -euo pipefail

usage() {
  echo "usage: $0 start DIR | stop DIR | run DIR COMMAND..." >&2
  exit 2
}
[ $# -ge 2 ] || usage
action=$1
dir=$(realpath -m "$2")
shift 2
host=$(hostname -s)
timeout=${START_TIMEOUT:-60}
export SLURM_CONF=$dir/slurm.conf

# The pid in FILE when that process is alive and is NAME (a reused pid is not ours).
ours() {
  local file=$1 name=$2 pid
  [ -s "$file" ] || return 1
  pid=$(tr -dc 0-9 <"$file")
  [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ] && echo "$pid"
}

# Stop the daemons of the pid FILE NAME pairs given: TERM to all at once (each takes 1-2 s to
# shut down), then KILL to any still running after 10 s.
stop_daemons() {
  local pids=() pid i
  while [ $# -ge 2 ]; do
    pid=$(ours "$1" "$2") && { kill -TERM "$pid" 2>/dev/null || true; pids+=("$pid"); }
    shift 2
  done
  for ((i = 0; i < 100; i++)); do
    local running=()
    for pid in ${pids[@]+"${pids[@]}"}; do [ -d "/proc/$pid" ] && running+=("$pid"); done
    [ ${#running[@]} -eq 0 ] && return 0
    sleep 0.1
  done
  echo "still running after 10 s, killed: ${running[*]}" >&2
  kill -KILL "${running[@]}" 2>/dev/null || true
}

# A command inside the cluster's network namespace.
in_net() {
  nsenter "--net=$dir/netns" "$@"
}

stop() {
  if ours "$dir/slurmctld.pid" slurmctld >/dev/null; then
    # Jobs first, so that no slurmstepd nor job outlives the daemons (bounded: 20 s).
    in_net scancel --quiet --full "--user=$(id -un)" 2>/dev/null || true
    for ((i = 0; i < 80; i++)); do
      [ -z "$(in_net squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.25
    done
  fi
  stop_daemons "$dir/slurmd.pid" slurmd "$dir/slurmctld.pid" slurmctld \
    "$dir/munge/munged.pid" munged
  if grep -qs " $dir/netns " /proc/self/mountinfo; then
    umount "$dir/netns"
  fi
}

# The last lines of each log, for a start that did not come up.
logs() {
  for log in "$dir"/log/*.log "$dir"/log/daemons.out "$dir"/munge/munged.log; do
    [ -f "$log" ] && { echo "--- $log"; tail -n 20 "$log"; }
  done >&2
}

start() {
  for tool in munged slurmctld slurmd sinfo sbatch unshare nsenter ip; do
    command -v "$tool" >/dev/null || {
      echo "$tool is missing: \`make slurm-deps\` (part of \`make test\`) installs slurm-wlm and munge" >&2
      exit 1
    }
  done
  [ "$(id -u)" = 0 ] || { echo "the cluster's daemons start as root; this is uid $(id -u)" >&2; exit 1; }
  for daemon in slurmd slurmctld munge/munged; do
    if ours "$dir/$daemon.pid" "${daemon#munge/}" >/dev/null; then
      echo "$daemon already runs for $dir" >&2
      exit 1
    fi
  done
  mkdir -p "$dir"/{state,spool,log,munge}
  # munged (the munge user) must reach its folder, which others must be able to enter (its
  # socket is there) but not write; it refuses a key that others can read.
  chmod 755 "$dir"
  head -c 128 /dev/urandom >"$dir/munge/munge.key"
  chown -R munge:munge "$dir/munge"
  chmod 755 "$dir/munge"
  chmod 600 "$dir/munge/munge.key"
  cat >"$SLURM_CONF" <<EOF
# Written by tests/slurm/cluster.sh: one node, this host, loopback only.
ClusterName=dmpibvs
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=${SLURM_CTLD_PORT:-16817}
SlurmdPort=${SLURMD_PORT:-16818}
CommunicationParameters=NoInAddrAny
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
MailProg=/bin/true
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  # The daemons' own output goes to a file: a caller reading this script's output through a
  # pipe would otherwise wait for the daemons to end.
  local out=$dir/log/daemons.out
  runuser -u munge -- munged \
    "--socket=$dir/munge/munge.socket" "--key-file=$dir/munge/munge.key" \
    "--pid-file=$dir/munge/munged.pid" "--log-file=$dir/munge/munged.log" \
    "--seed-file=$dir/munge/munged.seed" </dev/null >>"$out" 2>&1 || { logs; stop; exit 1; }
  touch "$dir/netns"
  unshare "--net=$dir/netns" true || { stop; exit 1; }
  # Slurm resolves with AI_ADDRCONFIG, which glibc answers only where some IPv4 address other
  # than 127.0.0.1 exists: a second loopback address gives it one, still on the loopback.
  in_net ip link set lo up || { stop; exit 1; }
  in_net ip addr add 127.0.0.2/8 dev lo || { stop; exit 1; }
  in_net slurmctld -c -f "$SLURM_CONF" </dev/null >>"$out" 2>&1 || { logs; stop; exit 1; }
  in_net slurmd -f "$SLURM_CONF" -N "$host" </dev/null >>"$out" 2>&1 || { logs; stop; exit 1; }
  local state="" i
  for ((i = 0; i < timeout * 4; i++)); do
    state=$(in_net sinfo -h -n "$host" -o %t 2>/dev/null || true)
    [ "$state" = idle ] && return 0
    sleep 0.25
  done
  echo "node $host not idle after $timeout s (state: '${state:-none}')" >&2
  logs
  stop
  exit 1
}

case $action in
  start) [ $# -eq 0 ] || usage; start ;;
  stop) [ $# -eq 0 ] || usage; stop ;;
  run) [ $# -gt 0 ] || usage; in_net "$@" ;;
  *) usage ;;
esac
