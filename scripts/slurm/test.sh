#!/usr/bin/env bash
# Sharding under a real scheduler: starts a one-node Slurm cluster on localhost (its own munged,
# slurmctld and slurmd, on their own socket, ports and folders), mines the demo clips as a
# 3-task array job of mine.sbatch with `sbatch`, merges them with merge.sbatch as a job that
# depends on the array (`sbatch --wait --dependency=afterok:…`), and checks that the merged
# dataset is byte-identical to one `depthmine mine` process over the same clips
# (scripts/output-digest.sh: index, records without their timings, every image and annotation).
# Stops its daemons and removes its folder on every exit.
#
# Skips (exit 0, saying why) only where the machine cannot run the daemons: no slurm-wlm or
# munge installed, not root, or the daemons fail to start; with DEPTHMINE_REQUIRE_SLURM=1 (CI)
# those are failures instead.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo="$PWD"
skip() {
  if [ "${DEPTHMINE_REQUIRE_SLURM:-0}" = 1 ]; then
    echo "error: the Slurm test cannot run: $*" >&2
    exit 1
  fi
  echo "skipped the Slurm test: $*"
  exit 0
}
for tool in slurmctld slurmd sbatch sinfo munged; do
  command -v "$tool" >/dev/null || skip "$tool not found (apt-get install slurm-wlm munge)"
done
[ "$(id -u)" = 0 ] || skip "starting munged and slurmd as a one-node cluster needs root"

export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
if [ -z "${DEPTHMINE:-}" ]; then
  cargo build --release --workspace --features depthmine-features/kornia
  DEPTHMINE="$CARGO_TARGET_DIR/release/depthmine"
fi
export DEPTHMINE

work="$(mktemp -d /tmp/depthmine-slurm.XXXXXX)"
chmod 711 "$work"
export SLURM_CONF="$work/slurm.conf"
stop() {
  for pid in "$work/slurmd.pid" "$work/slurmctld.pid"; do
    [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null || true
  done
  [ -S "$work/munge/munge.sock" ] && munged -s -S "$work/munge/munge.sock" >/dev/null 2>&1 || true
  sleep 1
  rm -rf "$work"
}
trap stop EXIT

# Inputs: the demo's three synthetic clips (image folders), and the one-process reference.
"$DEPTHMINE" demo --out "$work/demo" >/dev/null
ls -d "$work"/demo/clips/* > "$work/inputs.txt"
"$DEPTHMINE" mine "@$work/inputs.txt" --out "$work/reference" --no-progress >/dev/null

# munge with its own key and socket (a system munged, if any, is left alone).
mkdir -p "$work/munge" "$work/state" "$work/spool"
chmod 711 "$work/munge"
head -c 1024 /dev/urandom > "$work/munge/munge.key"
chmod 600 "$work/munge/munge.key"
munged --force -S "$work/munge/munge.sock" --key-file="$work/munge/munge.key" \
  --log-file="$work/munge/munged.log" --pid-file="$work/munge/munged.pid" \
  --seed-file="$work/munge/munged.seed" || skip "munged did not start: $(tail -3 "$work/munge/munged.log" 2>/dev/null)"

host="$(hostname -s)"
# Ports chosen per run, so a second test (or a real cluster) on the machine does not collide.
port=$((20000 + RANDOM % 20000))
cat > "$SLURM_CONF" <<CONF
ClusterName=depthmine-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.sock
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF" || skip "slurmctld did not start: $(tail -3 "$work/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || skip "slurmd did not start: $(tail -3 "$work/slurmd.log" 2>/dev/null)"
for _ in $(seq 60); do
  sinfo -h -o %t 2>/dev/null | grep -q idle && break
  sleep 0.5
done
sinfo -h -o %t | grep -q idle || skip "the node did not come up: $(tail -3 "$work/slurmd.log")"

cd "$work"
array=$(sbatch --parsable --array=0-2 --cpus-per-task=1 "$repo/scripts/slurm/mine.sbatch" "$work/inputs.txt" "$work/run")
sbatch --wait --dependency="afterok:$array" "$repo/scripts/slurm/merge.sbatch" "$work/run" >/dev/null || {
  cat "$work"/depthmine-*.log >&2
  echo "error: the merge job (after array job $array) failed" >&2
  exit 1
}
shards=$(ls "$work/run/shards" | wc -l)
videos=$(ls "$work/run/merged/manifests" | wc -l)
want="$(bash "$repo/scripts/output-digest.sh" "$work/reference")"
got="$(bash "$repo/scripts/output-digest.sh" "$work/run/merged")"
if [ "$want" != "$got" ] || [ "$shards" != 3 ] || [ "$videos" != 3 ]; then
  echo "error: the Slurm run differs from one process ($shards shards, $videos videos)" >&2
  echo "one process: $want" >&2
  echo "slurm:       $got" >&2
  exit 1
fi
echo "slurm: 3 array tasks + a dependent merge = one process, byte for byte ($(echo "$got" | tr '\n' ' '))"
