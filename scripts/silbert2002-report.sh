#!/usr/bin/env bash
# The reproduction report of Silbert, Grest & Landry 2002 (docs/reproduction.md), end to end:
#   1. uses the granulard at $GRANCTL_SERVER when one answers there, else starts one on a free
#      loopback port with its store in $GRANULAR_DATA_DIR (kept afterwards: a second run reuses
#      every job already computed, and a run that was stopped goes on where it was)
#   2. submits the study (client/examples/silbert2002.json, or the quick one with --quick)
#   3. waits until every job has ended, with progress
#   4. writes the HTML report (granctl fetch report) and its JSON beside it
#   5. stops the daemon it started (by its pid)
# Usage: scripts/silbert2002-report.sh [--quick] [-O FILE.html]
#   default FILE: docs/silbert2002-report.html (silbert2002-quick-report.html with --quick),
#   overwritten.
# Environment: GRANULAR_BUILD_DIR (build; the three programs must be built there),
#   GRANCTL_SERVER (a running daemon to use), GRANULAR_DATA_DIR (./silbert2002-data),
#   GRANULAR_JOBS (workers at once; default the number of cores), GRANULAR_THREADS (engine
#   threads per job; default 1).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=${GRANULAR_BUILD_DIR:-build}
spec=client/examples/silbert2002.json
out=docs/silbert2002-report.html
while [[ $# -gt 0 ]]; do
  case $1 in
    --quick)
      spec=client/examples/silbert2002-quick.json
      out=silbert2002-quick-report.html
      shift
      ;;
    -O | --out)
      [[ $# -ge 2 ]] || { echo "silbert2002-report: $1 needs a file" >&2; exit 2; }
      out=$2
      shift 2
      ;;
    *)
      echo "silbert2002-report: unknown argument $1 (usage: $0 [--quick] [-O FILE.html])" >&2
      exit 2
      ;;
  esac
done
data=${GRANULAR_DATA_DIR:-$root/silbert2002-data}
workers=${GRANULAR_JOBS:-$(nproc 2>/dev/null || echo 2)}
threads=${GRANULAR_THREADS:-1}
granctl=$root/$build/client/granctl
granulard=$root/$build/server/granulard
worker=$root/$build/server/worker/granular-worker
started=$(date +%s)

die() { printf 'silbert2002-report: %s\n' "$*" >&2; exit 1; }
for exe in "$granctl" "$granulard" "$worker"; do
  [[ -x $exe ]] || die "no $exe: build granulard granular-worker granctl in $build first"
done

pid=
stop_daemon() { [[ -n $pid ]] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null || true; }
trap stop_daemon EXIT
if [[ -n ${GRANCTL_SERVER:-} ]] && "$granctl" studies >/dev/null 2>&1; then
  echo "using the granulard at $GRANCTL_SERVER"
else
  mkdir -p "$data"
  log=$data/granulard.log
  : >"$log"
  # the whole study queues 1.5e12 particle-steps (14 jobs up to their time limit), above the
  # default quota of 1e12
  "$granulard" --listen 127.0.0.1:0 --data-dir "$data" --worker "$worker" --jobs "$workers" \
    --threads "$threads" --max-queued-particle-steps 1e13 >>"$log" 2>&1 </dev/null &
  pid=$!
  address=
  for _ in $(seq 1 300); do
    address=$(grep -m1 -o 'listening on [^ ]*' "$log" | cut -d' ' -f3 || true)
    [[ -n $address ]] && break
    kill -0 "$pid" 2>/dev/null || die "granulard exited; its log ($log): $(tail -20 "$log")"
    sleep 0.1
  done
  [[ -n $address ]] || die "granulard did not say 'listening on' within 30 s; see $log"
  export GRANCTL_SERVER=http://$address
  echo "granulard (pid $pid, $workers workers of $threads threads) on $GRANCTL_SERVER, store $data"
fi

study=$("$granctl" submit "$spec" -o json |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
echo "study $study ($spec)"
status=0
"$granctl" status "$study" --watch || status=$?
"$granctl" fetch report "$study" -O "$out" --force
"$granctl" fetch report "$study" --json -O "${out%.html}.json" --force
echo "study $study: $(( $(date +%s) - started )) s; report $out (exit $status: 1 if a job failed)"
exit "$status"
