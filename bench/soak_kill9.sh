#!/usr/bin/env bash
# Soak: pileflowd on a fresh store with a sweep of small 2D and 3D jobs (checkpoints every
# 0.3 s), killed with SIGKILL at KILLS random moments and restarted each time. At the end:
# every job succeeded, none lost or stored twice, PRAGMA integrity_check ok, and every job's
# state_hash and fits.json equal an uninterrupted `pileflow run` of the same spec.
# Usage: bench/soak_kill9.sh [KILLS] [SEED]   (defaults 100, 1); needs build/ and sqlite3.
set -euo pipefail
cd "$(dirname "$0")/.."
kills=${1:-100}
seed=${2:-1}
RANDOM=$seed
bin=$PWD/build
work=$(mktemp -d /tmp/pileflow-soak-XXXXXX)
db=$work/store.sqlite
port=$((20000 + RANDOM % 20000))
export PILEFLOW_ENDPOINT=tcp://127.0.0.1:$port PILEFLOW_USER=soak OMP_WAIT_POLICY=PASSIVE
pid=
start() {
  "$bin/pileflowd" --db "$db" --endpoint "$PILEFLOW_ENDPOINT" --workers 2 >>"$work/daemon.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do "$bin/pileflow" ping --timeout 0.2 --retries 1 >/dev/null 2>&1 && return; sleep 0.05; done
  echo "soak: pileflowd did not start" >&2; exit 1
}
sql() { sqlite3 "$db" "$1"; }

start
"$bin/pileflow" sweep --preset small-2d --set seed=1:8:1 --set duration_s=0.6 --set checkpoint_every_s=0.3 >/dev/null
"$bin/pileflow" sweep --preset small-3d --set seed=1:4:1 --set duration_s=0.05 --set checkpoint_every_s=0.3 >/dev/null
jobs=$(sql "SELECT count(*) FROM jobs")
running_kills=0 idle_kills=0 checkpoint_kills=0 bad_integrity=0
t0=$(date +%s)
for k in $(seq "$kills"); do
  # 20 ms .. 1.5 s after the start: some kills land during start-up recovery, most mid-run.
  sleep "$(printf '0.%03d' $((20 + RANDOM % 980)))"
  (( RANDOM % 2 )) && sleep 0.5
  kill -9 "$pid"; wait "$pid" 2>/dev/null || true
  running=$(sql "SELECT count(*) FROM jobs WHERE state = 'running'")
  if ((running > 0)); then running_kills=$((running_kills + 1)); else idle_kills=$((idle_kills + 1)); fi
  # A kill within a checkpoint write leaves its temporary file behind.
  ls "$db.checkpoints"/*.tmp >/dev/null 2>&1 && checkpoint_kills=$((checkpoint_kills + 1))
  [[ $(sql "PRAGMA integrity_check") == ok ]] || bad_integrity=$((bad_integrity + 1))
  start
done
soak_s=$(( $(date +%s) - t0 ))
until [[ $(sql "SELECT count(*) FROM jobs WHERE state IN ('queued','running')") == 0 ]]; do sleep 1; done
kill -TERM "$pid"; wait "$pid" || true

succeeded=$(sql "SELECT count(*) FROM jobs WHERE state = 'succeeded'")
distinct=$(sql "SELECT count(DISTINCT spec_hash) FROM jobs")
results=$(sql "SELECT count(*) FROM results")
attempts=$(sql "SELECT sum(attempts) FROM jobs")
resumed=$(sql "SELECT count(*) FROM events WHERE kind = 'resumed' AND message LIKE 'resumed from checkpoint%'")
refused=$(sql "SELECT count(*) FROM events WHERE kind = 'warning' AND message LIKE '%checkpoint%'")
integrity=$(sql "PRAGMA integrity_check")

# Every job against an uninterrupted local run of its stored spec.
start
mismatches=0
for id in $(sql "SELECT id FROM jobs ORDER BY id"); do
  "$bin/pileflow" show "$id" --json | python3 -c 'import json,sys; print(json.dumps(json.load(sys.stdin)["spec"]))' >"$work/spec-$id.json"
  "$bin/pileflow" export "$id" --out "$work/stored-$id" >/dev/null
  "$bin/pileflow" run --spec "$work/spec-$id.json" --out "$work/fresh-$id" --json >"$work/fresh-$id.json"
  stored_hash=$("$bin/pileflow" show "$id" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')
  fresh_hash=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["state_hash"])' "$work/fresh-$id.json")
  if [[ $stored_hash != "$fresh_hash" ]] || ! cmp -s "$work/stored-$id/fits.json" "$work/fresh-$id/fits.json"; then
    echo "soak: job $id differs from its uninterrupted run ($stored_hash vs $fresh_hash)"
    mismatches=$((mismatches + 1))
  fi
done
kill -TERM "$pid"; wait "$pid" || true

echo "kills: $kills in $soak_s s ($running_kills with jobs running, $idle_kills idle, $checkpoint_kills inside a checkpoint write)"
echo "jobs: $jobs submitted, $succeeded succeeded, $distinct distinct specs, $results results stored"
echo "attempts: $attempts in all ($resumed resumed from a checkpoint, $refused checkpoint warnings)"
echo "integrity_check: $integrity (not ok after $bad_integrity kills); uninterrupted-run mismatches: $mismatches"
echo "store and logs: $work"
[[ $succeeded == "$jobs" && $distinct == "$jobs" && $results == "$jobs" && $integrity == ok && $bad_integrity == 0 && $mismatches == 0 ]]
