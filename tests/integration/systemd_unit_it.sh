#!/usr/bin/env bash
# Checks deploy/granulard.service: `systemd-analyze verify` must accept it without a single
# warning (it exits 0 on unknown keys, so any output fails), the hardening directives must be
# there, and the offline exposure score of `systemd-analyze security` must stay at or below 2.0.
# The ExecStart binaries are replaced by the built ones, since verify checks that they exist.
# Exit 77 (skipped) where systemd-analyze is not installed.
# Usage: systemd_unit_it.sh UNIT GRANULARD WORKER
set -euo pipefail
unit=$1 granulard=$2 worker=$3
if ! command -v systemd-analyze >/dev/null; then
  echo "SKIPPED: systemd-analyze is not installed (apt-get install systemd)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -e "s#/usr/local/bin/granulard#$granulard#" -e "s#/usr/local/bin/granular-worker#$worker#" \
  "$unit" >"$tmp/granulard.service"
out=$(systemd-analyze verify --man=no "$tmp/granulard.service" 2>&1) || {
  echo "FAILED: systemd-analyze verify exited $?: $out"
  exit 1
}
if [[ -n "$out" ]]; then
  echo "FAILED: systemd-analyze verify warns: $out"
  exit 1
fi
for directive in '^User=granular$' '^PrivateTmp=yes$' '^ProtectSystem=strict$' \
                 '^ReadWritePaths=/var/lib/granular$' '^NoNewPrivileges=yes$' \
                 '^CapabilityBoundingSet=$' '^ProtectHome=yes$' \
                 '^SystemCallFilter=@system-service$'; do
  grep -q "$directive" "$unit" || { echo "FAILED: $unit lacks $directive"; exit 1; }
done
score=$(systemd-analyze security --offline=yes "$tmp/granulard.service" 2>&1 |
        sed -n 's/.*Overall exposure level for granulard.service: \([0-9.]*\).*/\1/p')
echo "systemd-analyze verify: clean; exposure level ${score:-?} (0 = locked down, 10 = none)"
[[ -n "$score" ]] || { echo "FAILED: no exposure score"; exit 1; }
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { echo "FAILED: exposure $score > 2.0"; exit 1; }
echo PASSED
