#!/usr/bin/env bash
# Usage: sweep_cluster.sh ROWFEED slurm|parallel. Issue #19: a small sweep run as 4 shards on
# a real engine and merged must equal the unsharded run byte for byte.
#   slurm:    starts munged, slurmctld and slurmd on this machine (a one-node cluster, its own
#             config, ports and sockets in a temporary folder), submits tools/slurm/submit.sh's
#             4-task array and the dependent merge, waits for the merge, compares, and stops
#             the daemons it started whatever happens. Needs root.
#   parallel: GNU parallel, 2 shards at a time, then rowfeed merge.
# Exit 77 (CTest SKIP_RETURN_CODE) only when the engine's packages are not installed.
set -uo pipefail
BIN=$(realpath "$1"); MODE=$2
SRC=$(cd "$(dirname "$0")/../.." && pwd)
SWEEP=(--design single --factor recipe.insertion_depth_mm=34,36,38,40 --trays 1 --seeds 2 --seed 3
       --config-dir "$SRC/config")
TMP=$(mktemp -d /tmp/rowfeed_sweep_cluster.XXXXXX); chmod 711 "$TMP"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$TMP"
}
trap cleanup EXIT
die() { echo "FAIL: $*"; for f in "$TMP"/*.log "$TMP"/munge/*.log "$TMP"/parts/*.out; do [ -f "$f" ] && { echo "== $f"; tail -20 "$f"; }; done; exit 1; }

unsharded() { "$BIN" sweep "${SWEEP[@]}" --no-progress --json "$TMP/whole.json" >"$TMP/whole.txt" || die "unsharded sweep failed"; }

if [ "$MODE" = parallel ]; then
  command -v parallel >/dev/null || { echo "SKIP: GNU parallel is not installed"; exit 77; }
  unsharded
  mkdir -p "$TMP/parts"
  parallel -j2 "$BIN" sweep "${SWEEP[@]}" --no-progress --shard {}/4 --parts-dir "$TMP/parts" ::: 1 2 3 4 \
    || die "parallel shards failed"
  "$BIN" merge "$TMP"/parts/*.json --json "$TMP/merged.json" >/dev/null || die "merge failed"
  cmp "$TMP/whole.json" "$TMP/merged.json" || die "merged JSON differs from the unsharded run"
  echo "ok: 4 shards through GNU parallel merged byte for byte ($(wc -c <"$TMP/whole.json") bytes)"
  exit 0
fi

for c in munged slurmctld slurmd sbatch squeue; do
  command -v "$c" >/dev/null || { echo "SKIP: $c not installed (Debian: slurmctld slurmd slurm-client munge)"; exit 77; }
done
[ "$(id -u)" -eq 0 ] || die "the Slurm test starts slurmctld and slurmd and needs root"
id munge >/dev/null 2>&1 || die "the munge package is installed but its user 'munge' is missing"
unsharded

# munge: a key of our own, its socket in our folder, run as the munge user.
M=$TMP/munge; mkdir -p "$M"
dd if=/dev/urandom of="$M/munge.key" bs=1 count=1024 status=none
chown -R munge:munge "$M"; chmod 711 "$M"; chmod 400 "$M/munge.key"  # munged wants its socket folder o+x
setpriv --reuid=munge --regid=munge --init-groups munged -F --key-file="$M/munge.key" --socket="$M/munge.sock" \
  --pid-file="$M/munged.pid" --log-file="$M/munged.log" --seed-file="$M/munged.seed" 2>>"$M/munged.log" &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$M/munge.sock" ] && break; sleep 0.1; done
[ -S "$M/munge.sock" ] || die "munged did not start: $(cat "$M/munged.log" 2>/dev/null)"

# Two free ports for slurmctld and slurmd.
free_port() {
  local p
  for _ in $(seq 100); do
    p=$((20000 + RANDOM % 20000))
    ss -ltn | awk '{print $4}' | grep -q ":$p\$" || { echo "$p"; return; }
  done
  echo 0
}
P1=$(free_port); P2=$(free_port); [ "$P2" = "$P1" ] && P2=$((P1 + 1))
HOST=$(hostname -s)
mkdir -p "$TMP/state" "$TMP/spool" "$TMP/parts"
export SLURM_CONF=$TMP/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=rowfeed
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$P1
SlurmdPort=$P2
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$M/munge.sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/slurmctld.log
SlurmdLogFile=$TMP/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=rowfeed Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -i -f "$SLURM_CONF" >>"$TMP/slurmctld.log" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" >>"$TMP/slurmd.log" 2>&1 &
PIDS+=($!)
up=0
for _ in $(seq 150); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
  sleep 0.2
done
[ $up -eq 1 ] || die "the one-node cluster did not come up: $(sinfo 2>&1 | tail -2)"

start=$(date +%s)
ids=$(ROWFEED=$BIN bash "$SRC/tools/slurm/submit.sh" 4 "$TMP/parts" "$TMP/merged.json" -- "${SWEEP[@]}") \
  || die "submit failed: $ids"
echo "submitted: $ids"
merge=${ids##* }
# Wait for the merge job to leave the queue (it runs after all four array tasks).
for _ in $(seq 900); do
  [ -z "$(squeue -h -j "$merge" 2>/dev/null)" ] && break
  sleep 0.2
done
[ -z "$(squeue -h -j "$merge" 2>/dev/null)" ] || die "the merge job $merge is still queued: $(squeue 2>&1)"
[ -f "$TMP/merged.json" ] || die "the merge job wrote no result"
cmp "$TMP/whole.json" "$TMP/merged.json" || die "merged JSON differs from the unsharded run"
n=$(ls "$TMP"/parts/sweep-*-part-*-of-4.json | wc -l)
[ "$n" -eq 4 ] || die "expected 4 part files, found $n"
echo "== shard 1's job output:"; cat "$TMP/parts/shard-1.out"
echo "== the merge job's output (first lines):"; head -n 12 "$TMP/parts/merge.out"
echo "ok: 4-task Slurm array + dependent merge equal to the unsharded run byte for byte ($(wc -c <"$TMP/whole.json") bytes, $(( $(date +%s) - start )) s)"
