#!/usr/bin/env bash
# CTest openapi.lint: redocly lint of the OpenAPI document (redocly.yaml beside this script), a
# TypeScript client's types generated from it by openapi-typescript, and those types compiled
# by tsc --strict. The tools are pinned in package-lock.json (npm ci --prefix tests/openapi);
# exit 77 (skipped) only where they are not installed.
#   tests/openapi/lint.sh server/http/openapi.json
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
document=$1
bin=$here/node_modules/.bin
for tool in redocly openapi-typescript tsc; do
  if [[ ! -x $bin/$tool ]]; then
    echo "SKIPPED: $bin/$tool is missing; run npm ci --prefix tests/openapi --no-audit --no-fund"
    exit 77
  fi
done
# no telemetry, no update check: the test runs offline
export REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin/redocly" lint --config "$here/redocly.yaml" "$document"
"$bin/openapi-typescript" "$document" -o "$tmp/granulard.d.ts"
"$bin/tsc" --noEmit --strict "$tmp/granulard.d.ts"
echo "lint, types and their compilation: ok"
