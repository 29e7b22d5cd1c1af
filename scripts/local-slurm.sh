#!/usr/bin/env bash
# Starts a single-node Slurm cluster on this machine and runs a sharded study through it:
# `sbatch --array=1-N --wait scripts/slurm-shard.sbatch`, then `--merge`, then checks that the
# merged outputs equal the unsharded run's bit for bit (scripts/same-outputs.py).
#
#   scripts/local-slurm.sh [SHARDS [RUNS]]      # default: 4 shards of a 64-run study (4 blocks)
#
# Slurm and munge come from Debian's packages (slurm-wlm, munge; installed here when missing,
# which needs root). Nothing system-wide is configured: munged, slurmctld and slurmd run by hand
# (no systemd) with a key, a slurm.conf and state of their own in a temporary folder, on ports
# 16817 and 16818 of this host; process tracking by /proc (proctrack/linuxproc), no cgroup
# plugins, no accounting. Everything started is stopped on exit. Outputs: target/slurm-check/.
set -euo pipefail
cd "$(dirname "$0")/.."
shards=${1:-4}
runs=${2:-64}
t0=$SECONDS

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  if [ "$(id -u)" != 0 ]; then
    echo "error: slurm-wlm and munge are not installed, and installing them needs root" >&2
    exit 1
  fi
  echo "installing slurm-wlm and munge (Debian)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

cargo build --release -p xtask
target=$(cargo metadata --format-version 1 --no-deps |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
export XTASK=$target/release/xtask

work=$(mktemp -d /tmp/registration-slurm.XXXXXX)
chmod 755 "$work" # munged wants its socket's folder reachable
mkdir -p "$work/state" "$work/spool"
stop() {
  local pids=()
  for p in slurmd slurmctld munged; do
    if [ -s "$work/$p.pid" ]; then pids+=("$(cat "$work/$p.pid")"); fi
  done
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  # slurmctld saves its state before it exits: wait for them (10 s at most).
  for _ in $(seq 50); do
    local alive=0
    for pid in "${pids[@]}"; do if kill -0 "$pid" 2>/dev/null; then alive=1; fi; done
    [ "$alive" = 0 ] && break
    sleep 0.2
  done
  if [ "${keep_work:-1}" = 0 ]; then rm -rf "$work"; fi
}
logs() {
  for f in munged.log slurmctld.log slurmd.log slurmctld.out slurmd.out; do
    if [ -s "$work/$f" ]; then echo "--- $work/$f"; tail -n 20 "$work/$f"; fi
  done
}
trap stop EXIT

head -c 1024 /dev/urandom >"$work/munge.key"
chmod 400 "$work/munge.key"
munged --force --socket="$work/munge.socket" --key-file="$work/munge.key" \
  --log-file="$work/munged.log" --pid-file="$work/munged.pid" --seed-file="$work/munged.seed"

host=$(hostname -s)
cat >"$work/slurm.conf" <<CONF
ClusterName=registration-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
for _ in $(seq 60); do
  if sinfo -h -o %t 2>/dev/null | grep -qx idle; then break; fi
  sleep 1
done
if ! sinfo -h -o %t 2>/dev/null | grep -qx idle; then
  echo "error: the Slurm node did not come up within 60 s" >&2
  logs
  exit 1
fi
echo "Slurm up in $((SECONDS - t0)) s (since the start of this script): $(sinfo -h -o '%P %D %t %N')"

out=target/slurm-check
rm -rf "$out"
mkdir -p "$out"
t1=$SECONDS
if ! sbatch --array=1-"$shards" --wait --output="$out/job-%a.log" \
  scripts/slurm-shard.sbatch "$out/shards" reproduce-paper --runs "$runs"; then
  echo "error: the job array failed" >&2
  tail -n 20 "$out"/job-*.log >&2 || true
  logs
  exit 1
fi
echo "job array of $shards shards done in $((SECONDS - t1)) s"
"$XTASK" reproduce-paper --merge "$out"/shards/shard-*-of-"$shards".json --out "$out/merged"
"$XTASK" reproduce-paper --runs "$runs" --out "$out/unsharded"
python3 scripts/same-outputs.py "$out/unsharded" "$out/merged"
keep_work=0 # the logs are kept only when something failed
echo "Slurm check passed in $((SECONDS - t0)) s"
