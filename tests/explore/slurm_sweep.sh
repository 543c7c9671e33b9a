#!/usr/bin/env bash
# A real single-node Slurm on this machine, started in a temporary folder
# (munged, slurmctld, slurmd on loopback ports of their own), runs a 12-task
# sweep through sbatch as `cairn explore --slurm` submits it: the job array,
# then the merge job after it. Its merged results must equal the same sweep
# run locally with --jobs 2. Then one task's result is removed, as if its
# array task had failed, and --slurm again resubmits only that shard.
# The daemons are stopped at the end, whatever happens.
#   slurm_sweep.sh CAIRN LIBRARY WORKDIR
# Exit 77 (ctest: skipped) only when Slurm's or munge's programs are missing.
set -euo pipefail
cairn=$1
library=$2
work=$3

for tool in munged slurmctld slurmd sbatch squeue scontrol; do
  if ! command -v "$tool" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$tool" ]; then
    echo "SKIPPED: $tool is missing (Debian's slurm-wlm and munge; make setup installs them)"
    exit 77
  fi
done
PATH=$PATH:/usr/sbin

rm -rf "$work"
mkdir -p "$work"
work=$(cd "$work" && pwd)
cluster=$work/cluster
mkdir -p "$cluster"/{state,spool,log,munge}
chmod 700 "$cluster/munge"
host=$(hostname -s)
port=$((20000 + $$ % 20000))

stop_cluster() {
  export SLURM_CONF=$cluster/slurm.conf
  scontrol shutdown >/dev/null 2>&1 || true
  for pidfile in "$cluster/slurmd.pid" "$cluster/slurmctld.pid" "$cluster/munge/munged.pid"; do
    [ -s "$pidfile" ] || continue
    pid=$(cat "$pidfile")
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
}
fail() {
  echo "FAIL: $*"
  for log in "$cluster"/log/*.log "$work"/slurm-out/slurm/*.out; do
    [ -f "$log" ] && { echo "--- $log"; tail -20 "$log"; }
  done
  exit 1
}
trap stop_cluster EXIT

# ---- munge: its own key and socket ----
head -c 1024 /dev/urandom > "$cluster/munge/munge.key"
chmod 600 "$cluster/munge/munge.key"
munged --force --socket="$cluster/munge/socket" --key-file="$cluster/munge/munge.key" \
  --log-file="$cluster/log/munged.log" --pid-file="$cluster/munge/munged.pid" \
  --seed-file="$cluster/munge/seed" || fail "munged did not start"

# ---- Slurm: one node, this machine, its cores ----
cat > "$cluster/slurm.conf" <<EOF
ClusterName=cairntest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$cluster/munge/socket
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
StateSaveLocation=$cluster/state
SlurmdSpoolDir=$cluster/spool
SlurmctldPidFile=$cluster/slurmctld.pid
SlurmdPidFile=$cluster/slurmd.pid
SlurmctldLogFile=$cluster/log/slurmctld.log
SlurmdLogFile=$cluster/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=cairn Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$cluster/slurm.conf
slurmctld -c || fail "slurmctld did not start"
slurmd || fail "slurmd did not start"
for _ in $(seq 100); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 0.2
done
sinfo -h -o %T | grep -q idle || fail "the node never became idle: $(sinfo 2>&1)"

# ---- the sweep: 2-stone towers, 2 presets x 6 seeds ----
cat > "$work/sweep.json" <<EOF
{
  "schema": "cairn.explore/1",
  "library": "$library",
  "structures": [{"kind": "tower", "stones": 2}],
  "presets": ["default", "paper"],
  "seeds": {"from": 1, "count": 6}
}
EOF

# Waits for job $1 to leave the queue (at most $2 s).
wait_job() {
  for _ in $(seq $(($2 * 2))); do
    [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
    sleep 0.5
  done
  fail "job $1 still queued after $2 s: $(squeue 2>&1)"
}
merge_job() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['merge_job'])" "$1"; }

out=$work/slurm-out
"$cairn" explore "$work/sweep.json" -o "$out" --slurm --max-parallel 2 --partition cairn \
  > "$work/submit.txt" || fail "cairn explore --slurm: $(cat "$work/submit.txt")"
cat "$work/submit.txt"
grep -q "submitted array job .* (0-11%2: 12 shards of 12 tasks)" "$work/submit.txt" ||
  fail "unexpected submission: $(cat "$work/submit.txt")"
wait_job "$(merge_job "$out/slurm/submitted.json")" 600
[ -s "$out/results.json" ] || fail "the merge job wrote no results.json"
grep -q "merged 12 of 12 tasks" "$out/slurm/merge.out" || fail "merge: $(cat "$out/slurm/merge.out")"
ls "$out"/slurm/shard-*.out | wc -l | grep -qx 12 || fail "not one log per array task"

"$cairn" explore "$work/sweep.json" -o "$work/local-out" --jobs 2 --quiet ||
  fail "the local sweep failed"

same_results() {
  python3 - "$1" "$2" <<'EOF'
import json, sys
def load(path):
    document = json.load(open(path))
    document.pop("spec")
    for entry in document["results"]:
        entry.pop("timings")
    return document
a, b = load(sys.argv[1]), load(sys.argv[2])
if a != b:
    print("results differ:", json.dumps(a)[:400], "\n", json.dumps(b)[:400])
    sys.exit(1)
print("identical:", a["done"], "of", a["tasks"], "tasks,", a["standing_complete"], "complete and standing")
EOF
}
same_results "$out/results.json" "$work/local-out/results.json" ||
  fail "Slurm's results differ from the local run's"

# ---- a failed array task: its result gone, resubmitted alone ----
rm "$out/tasks/0007/result.json"
"$cairn" explore merge "$out" > "$work/merge-missing.txt" && fail "merge with a task missing exited 0"
grep -q "1 tasks not done: 0007 (log $out/slurm/shard-7.out)" "$work/merge-missing.txt" ||
  fail "the missing task is not listed with its log: $(cat "$work/merge-missing.txt")"
"$cairn" explore "$work/sweep.json" -o "$out" --slurm > "$work/resubmit.txt" ||
  fail "resubmission: $(cat "$work/resubmit.txt")"
grep -q "submitted array job .* (7: 1 shards of 12 tasks)" "$work/resubmit.txt" ||
  fail "the resubmission is not shard 7 alone: $(cat "$work/resubmit.txt")"
wait_job "$(merge_job "$out/slurm/submitted.json")" 300
same_results "$out/results.json" "$work/local-out/results.json" ||
  fail "the resubmitted sweep's results differ"
echo "PASS: the sweep through Slurm equals the local one, and a lost task is resubmitted alone"
