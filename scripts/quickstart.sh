#!/usr/bin/env bash
# Quickstart: from a fresh clone to the statistics of a small version of the paper's friction
# study (Silbert et al. 2002: mu = 0 and 0.5 on a rough base, two seeds each).
#   1. installs what is missing (deploy/install-deps.sh; uses sudo when not root)
#   2. configures and builds granulard, granular-worker and granctl (Release, in ./build)
#   3. starts granulard on 127.0.0.1:8470 (another free port if that one is taken) with its
#      SQLite store in ./granular-data, or reuses a granulard already answering there
#   4. submits client/examples/quickstart-study.json and waits with progress
#   5. prints the aggregated results JSON (granctl fetch results STUDY_ID) and a summary table,
#      saves a few plots under ./granular-data/quickstart-plots/
#   6. leaves the daemon running, and says how to stop it.
# Usage: scripts/quickstart.sh
# Environment: GRANULAR_BUILD_DIR (build), GRANULAR_PORT (8470), GRANULAR_DATA_DIR
# (./granular-data; its token file is what granctl sends), GRANULAR_JOBS (concurrent workers; default the number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=${GRANULAR_BUILD_DIR:-build}
port=${GRANULAR_PORT:-8470}
data=${GRANULAR_DATA_DIR:-$root/granular-data}
cores=$(nproc 2>/dev/null || echo 2)
workers=${GRANULAR_JOBS:-$cores}
spec=client/examples/quickstart-study.json
started=$(date +%s)

step() { printf '\n==> %s\n' "$*"; }
die() { printf 'quickstart: %s\n' "$*" >&2; exit 1; }

step "1/5 installing what is missing (deploy/install-deps.sh)"
deploy/install-deps.sh

step "2/5 configuring and building in $build (this takes a few minutes the first time)"
npm ci --prefix server/web --no-audit --no-fund >/dev/null  # the dashboard's three.js, pinned
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$cores" --target granulard granular-worker granctl
granctl=$root/$build/client/granctl
granulard=$root/$build/server/granulard
worker=$root/$build/server/worker/granular-worker
for exe in "$granctl" "$granulard" "$worker"; do
  [[ -x $exe ]] || die "the build did not produce $exe"
done

step "3/5 starting granulard"
server=http://127.0.0.1:$port
# granulard keeps its bearer token in $data/token; granctl reads it there
export GRANULAR_DATA_DIR=$data
if "$granctl" --server "$server" studies >/dev/null 2>&1; then
  echo "a granulard already answers on $server; using it"
  pid=$(cat "$data/granulard.pid" 2>/dev/null || echo "?")
else
  listen=127.0.0.1:$port
  if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
    echo "port $port is taken by something else; letting granulard pick a free port"
    listen=127.0.0.1:0
  fi
  mkdir -p "$data"
  log=$data/granulard.log
  : >"$log"
  nohup "$granulard" --listen "$listen" --data-dir "$data" --worker "$worker" --jobs "$workers" \
    >>"$log" 2>&1 </dev/null &
  pid=$!
  echo "$pid" >"$data/granulard.pid"
  address=
  for _ in $(seq 1 300); do
    address=$(grep -m1 -o 'listening on [^ ]*' "$log" | cut -d' ' -f3 || true)
    [[ -n $address ]] && break
    kill -0 "$pid" 2>/dev/null || die "granulard exited; its log ($log):
$(tail -20 "$log")"
    sleep 0.1
  done
  [[ -n $address ]] || die "granulard did not say 'listening on' within 30 s; see $log"
  server=http://$address
  echo "granulard (pid $pid) listens on $server; store and job files in $data; log $log"
fi
export GRANCTL_SERVER=$server

step "4/5 submitting $spec and waiting (Ctrl-C stops waiting, not the jobs)"
study=$("$granctl" submit "$spec" -o json |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
echo "study $study"
watch_status=0
"$granctl" status "$study" --watch || watch_status=$?

step "5/5 results"
results=$data/quickstart-results.json
"$granctl" fetch results "$study" >"$results"
echo "aggregated results JSON (GET $server/v1/studies/$study/results, saved to $results):"
cat "$results"
echo
echo
"$granctl" fetch results "$study" -o table
plots=$data/quickstart-plots
mkdir -p "$plots"
jobs=$("$granctl" jobs --study "$study" --state succeeded -o json |
  python3 -c 'import json, sys; print(" ".join(j["id"] for j in json.load(sys.stdin)["jobs"]))')
for job in $jobs; do
  for name in pfn force_network; do
    "$granctl" fetch plot "$job" "$name" -O "$plots/$job-$name.svg" --force 2>/dev/null || true
  done
done
"$granctl" fetch plot "$study" pfn_small_force --study -O "$plots/$study-pfn_small_force.svg" --force \
  2>/dev/null || true

elapsed=$(($(date +%s) - started))
cat <<DONE

Plots: $plots/ (every plot of a job: granctl fetch plot JOB_ID lists them;
       over HTTP: $server/v1/jobs/JOB_ID/plots/NAME.svg)
More:  granctl status $study ; granctl fetch results JOB_ID ; granctl fetch contacts JOB_ID -O c.csv
       python3 client/examples/fetch_pfn.py $server $study
Dashboard: open $server/ in a browser and paste the token of $data/token (docs/dashboard.md)
Daemon: granulard is still running (pid $pid) on $server, store in $data.
        Use it: export GRANCTL_SERVER=$server GRANULAR_DATA_DIR=$data
        Stop it: kill $pid    (SIGTERM; running jobs resume from their checkpoint on restart)
Quickstart wall time: ${elapsed} s
DONE
exit "$watch_status"
