#!/usr/bin/env bash
# The cluster recipe of docs/cluster.md, submitted to a real Slurm: a throwaway single-node
# cluster (slurmctld + slurmd + munged) whose configuration, state, spool and logs live in a
# temporary folder; nothing under /etc is touched. The job files are the `sweep.sbatch` and
# `merge.sbatch` code blocks of docs/cluster.md, and the submission is its submit block; only
# the sample count and the CPUs per task are scaled down, and the script says so.
#
# It checks: every array task's exit code; that the merge started after the last task ended;
# that the merged sweep.csv and sweep_summary.csv equal the unsharded run byte for byte; that
# the merge's --verify step passed. Then it submits the array again with one task given a bad
# scenario path, and checks that `afterok` keeps the merge from running.
#
# Run as root from a clone: `bash .ci/slurm.sh` (it builds the release binary if needed).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
source .ci/release.sh
twip_bin=${TWIP_BIN:-$(twip_release)}

say() { printf 'slurm.sh: %s\n' "$*"; }
fail() { printf 'slurm.sh: FAILED: %s\n' "$*" >&2; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge from Debian's packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

tmp=$(mktemp -d /tmp/twip-slurm.XXXXXX)
pids=()
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    say "logs kept in $tmp"
    for f in "$tmp"/log/* "$tmp"/work/logs/*; do
      [ -f "$f" ] && { echo "== $f"; tail -n 20 "$f"; }
    done
  else
    rm -rf "$tmp"
  fi
  exit "$rc"
}
trap cleanup EXIT INT TERM
mkdir -p "$tmp"/{state,spool,log,munge,work}

# munge: a key of our own and a socket in the temporary folder.
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
chmod 700 "$tmp/munge"
munged --force --foreground --key-file="$tmp/munge/munge.key" \
  --socket="$tmp/munge/munge.socket" --pid-file="$tmp/munge/munged.pid" \
  --seed-file="$tmp/munge/munged.seed" --log-file="$tmp/log/munged.log" >>"$tmp/log/munged.out" 2>&1 &
pids+=($!)

host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
# Ports of our own, so that a Slurm already on the machine is not disturbed.
export SLURM_CONF="$tmp/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=twip-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=3600
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

for _ in $(seq 50); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$tmp/munge/munge.socket" ] || fail "munged did not start"
slurmctld -D -i -f "$SLURM_CONF" >>"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
  state=$(sinfo -h -N -o %t 2>/dev/null | head -n1 || true)
  [ "$state" = "idle" ] && break
  sleep 0.2
done
[ "$state" = "idle" ] || fail "the node did not come up (state '$state')"
say "single-node Slurm up: $(sinfo --version), node $host with $cpus CPUs"

# The job files, from docs/cluster.md: the bash block after each name's first mention.
block() { # block FILE-NAME-IN-BACKTICKS [N]: the Nth bash code block after that line
  awk -v name="$1" -v want="${2:-1}" '
    !found && index($0, name) == 1 { found = 1; next }
    found && /^```bash$/ { inside = 1; n++; next }
    inside && /^```$/ { inside = 0; if (n == want) exit; next }
    inside && n == want { print }
  ' "$repo/docs/cluster.md"
}
work="$tmp/work"
cd "$work"
ln -s "$repo/configs" configs
block '`sweep.sbatch`' >sweep.docs
block '`merge.sbatch`' >merge.docs
block '`merge.sbatch`' 2 >submit.sh
for f in sweep.docs merge.docs submit.sh; do
  [ -s "$f" ] || fail "no code block for $f in docs/cluster.md"
done
grep -q -- '--monte-carlo 10000' sweep.docs || fail "sweep.sbatch no longer says --monte-carlo 10000"
grep -q -- '--cpus-per-task=4' sweep.docs || fail "sweep.sbatch no longer says --cpus-per-task=4"
grep -q -- '--verify' merge.docs || fail "merge.sbatch has no --verify step"
sed -e 's/--monte-carlo 10000/--monte-carlo 64/' -e 's/--cpus-per-task=4/--cpus-per-task=1/' \
  sweep.docs >sweep.sbatch
cp merge.docs merge.sbatch
say "scaled down for this node: --monte-carlo 10000 -> 64, --cpus-per-task=4 -> 1 (as docs/cluster.md notes for a small node)"
diff sweep.docs sweep.sbatch || true

export PATH="$(dirname "$twip_bin"):$PATH"
export RAYON_NUM_THREADS=1

# Waits (at most $1 seconds) until none of the given jobs is pending or running.
wait_jobs() {
  local limit=$1; shift
  local end=$((SECONDS + limit))
  while [ $SECONDS -lt $end ]; do
    local left
    left=$(squeue -h -j "$(IFS=,; echo "$*")" -t PD,R,CG -o %i 2>/dev/null | wc -l)
    [ "$left" -eq 0 ] && return 0
    sleep 1
  done
  return 1
}
# The field $2 (e.g. JobState) of every record of job $1 (an array gives one per task).
field() { scontrol -o show job "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
epoch() { date -d "$1" +%s; }

say "submitting as docs/cluster.md does:"
cat submit.sh
# The submit block, run as printed; the array's id is the block's $array.
array=$(bash -c "set -euo pipefail; source ./submit.sh >submit.out; echo \$array")
merge=$(squeue -h --name=twip-merge -o %i | head -n1)
[ -n "$array" ] && [ -n "$merge" ] || fail "submission did not give an array and a merge job"
say "array job $array, merge job $merge"
wait_jobs 150 "$array" "$merge" || fail "jobs still queued after 150 s: $(squeue -h)"

# Every task exited 0.
tasks=$(field "$array" JobState | wc -l)
[ "$tasks" -eq 16 ] || fail "the array has $tasks tasks, not 16"
bad=$(paste <(field "$array" ArrayTaskId) <(field "$array" JobState) <(field "$array" ExitCode) \
  | awk '$2 != "COMPLETED" || $3 != "0:0"')
[ -z "$bad" ] || fail "tasks that did not exit 0: $bad"
say "16 tasks COMPLETED with exit code 0:0"
[ "$(field "$merge" JobState)" = COMPLETED ] && [ "$(field "$merge" ExitCode)" = 0:0 ] \
  || fail "the merge job: $(field "$merge" JobState) $(field "$merge" ExitCode)"
last_end=$(field "$array" EndTime | while read -r t; do epoch "$t"; done | sort -n | tail -n1)
merge_start=$(epoch "$(field "$merge" StartTime)")
[ "$merge_start" -ge "$last_end" ] || fail "the merge started at $merge_start, before the last task ended ($last_end)"
for f in shards/task-*/parameter/sweep_shard*of16.csv; do
  [ "$f" -ot merged/parameter/sweep.csv ] || fail "$f is newer than the merged sweep.csv"
done
say "the merge started after the last task ended ($merge_start >= $last_end)"

# The merge's output: the --verify step passed.
grep -q '^verified: reran 8 point(s)' logs/merge-"$merge".out \
  || fail "the merge's --verify step did not report: $(cat logs/merge-"$merge".out)"
say "$(grep '^verified:' logs/merge-"$merge".out)"

# Merged equals unsharded, byte for byte: the same sweep, run whole.
sweep_line=$(grep -A3 '^twip sweep' sweep.sbatch | tr -d '\\\n' | sed -e 's/--shard auto.*//')
eval "$sweep_line --out whole" >/dev/null
for f in sweep.csv sweep_summary.csv; do
  cmp "merged/parameter/$f" "whole/parameter/$f" || fail "merged $f differs from the unsharded run's"
done
say "merged sweep.csv and sweep_summary.csv equal the unsharded run byte for byte ($(($(wc -l <merged/parameter/sweep.csv) - 1)) rows)"

# A task that fails keeps the merge from running.
rm -rf shards merged
sed -e 's|^twip sweep configs/parameter.toml|scenario=configs/parameter.toml; [ "$SLURM_ARRAY_TASK_ID" = 3 ] \&\& scenario=configs/missing.toml\ntwip sweep "$scenario"|' \
  sweep.sbatch >sweep.bad
grep -q missing.toml sweep.bad || fail "could not make the failing array"
mv sweep.bad sweep.sbatch
array=$(bash -c "set -euo pipefail; source ./submit.sh >submit.out; echo \$array")
merge=$(squeue -h --name=twip-merge -o %i | head -n1)
say "failing array $array (task 3 given configs/missing.toml), merge job $merge"
end=$((SECONDS + 150))
while [ $SECONDS -lt $end ]; do
  left=$(squeue -h -j "$array" -t PD,R,CG -o %i | wc -l)
  [ "$left" -eq 0 ] && break
  sleep 1
done
[ "$left" -eq 0 ] || fail "the failing array is still queued"
failed=$(paste <(field "$array" ArrayTaskId) <(field "$array" JobState) | awk '$2 != "COMPLETED" { print $1 }')
[ "$failed" = 3 ] || fail "expected task 3 alone to fail, got '$failed'"
sleep 2
state=$(field "$merge" JobState)
reason=$(field "$merge" Reason)
[ "$state" = PENDING ] || [ "$state" = CANCELLED ] || fail "the merge job is $state after a failed task"
[ ! -e merged ] || fail "the merge wrote outputs after a failed task"
say "task 3 FAILED (exit $(paste <(field "$array" ArrayTaskId) <(field "$array" ExitCode) | awk '$1 == 3 { print $2 }')); the merge is $state ($reason) and wrote nothing"
scancel "$merge" 2>/dev/null || true
say "passed"
