#!/usr/bin/env bash
# Builds the libFuzzer targets with clang++ in their own build directory (ASan + UBSan at -O1,
# the whole server instrumented; about 3 minutes cold on two cores) and runs each for RUNS
# inputs, starting from tests/fuzz/corpus/ and replaying tests/fuzz/regressions/ (inputs that
# once crashed) first. Fails on any crash, leak, sanitizer report or timeout; the offending
# input is kept in BUILD_DIR/artifacts/. Prints one line per target: executions, cov: and ft:
# of libFuzzer's final report.
# Usage: tests/fuzz/run.sh [--if-built | --build-only] RUNS [BUILD_DIR]
#   (default BUILD_DIR: build-fuzz in the source tree)
#   --if-built: exit 77 (skipped) unless BUILD_DIR has been configured already, so that the
#     test suite (fuzz.smoke) updates and runs a fuzz build but never starts one;
#   --build-only: configure and build, run nothing (the set-up step; RUNS is not given).
# Exit 77 (skipped) where clang++ or libFuzzer's runtime (libclang-rt-14-dev) is missing.
set -euo pipefail
if_built=0
build_only=0
if [[ "${1:-}" == --if-built ]]; then
  if_built=1
  shift
elif [[ "${1:-}" == --build-only ]]; then
  build_only=1
  shift
fi
usage="usage: run.sh [--if-built] RUNS [BUILD_DIR] | run.sh --build-only [BUILD_DIR]"
if ((build_only)); then
  runs=0
else
  runs=${1:?$usage}
  shift
  [[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "run.sh: RUNS must be a positive integer, not '$runs'" >&2; exit 2; }
fi
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$src/build-fuzz}
cxx=${CXX_FUZZ:-clang++}
if ((if_built)) && [[ ! -f "$build/CMakeCache.txt" ]]; then
  echo "SKIPPED: no fuzz build in $build; create one with: tests/fuzz/run.sh 100000 $build"
  exit 77
fi

probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' \
  >"$probe/probe.cpp"
if ! command -v "$cxx" >/dev/null || ! "$cxx" -fsanitize=fuzzer "$probe/probe.cpp" \
     -o "$probe/probe" 2>/dev/null; then
  echo "SKIPPED: $cxx -fsanitize=fuzzer is unavailable (apt-get install clang libclang-rt-14-dev)"
  exit 77
fi

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
t0=$(date +%s)
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
  -DCMAKE_CXX_COMPILER="$cxx" -DGRANULAR_FUZZ=ON "${launcher[@]}" >"$probe/configure.log" 2>&1 ||
  { cat "$probe/configure.log"; exit 1; }
cmake --build "$build" -j"${FUZZ_BUILD_JOBS:-2}" --target fuzz_study_spec fuzz_http_request \
  >"$build/build.log" 2>&1 || { tail -50 "$build/build.log"; exit 1; }
echo "built the fuzz targets in $(( $(date +%s) - t0 )) s"
((build_only)) && exit 0

status=0
for name in study_spec http_request; do
  fuzzer="$build/tests/fuzz/fuzz_$name"
  corpus="$build/corpus/$name"
  artifacts="$build/artifacts/$name"
  mkdir -p "$corpus" "$artifacts"
  regressions="$src/tests/fuzz/regressions/$name"
  if [[ -d "$regressions" ]] && compgen -G "$regressions/*" >/dev/null; then
    "$fuzzer" -runs=1 "$regressions"/* >"$build/$name.regressions.log" 2>&1 ||
      { echo "FAILED: $name regression inputs"; tail -40 "$build/$name.regressions.log"; status=1; }
  fi
  t1=$(date +%s)
  log="$build/$name.log"
  if ! "$fuzzer" -runs="$runs" -max_len=4096 -timeout=10 -rss_limit_mb=4096 \
       -print_final_stats=1 -artifact_prefix="$artifacts/" \
       "$corpus" "$src/tests/fuzz/corpus/$name" \
       >"$log" 2>&1; then
    echo "FAILED: fuzz_$name (input kept in $artifacts/)"
    grep -m 20 -E "ERROR|SUMMARY|Test unit written|==[0-9]+==" "$log" || tail -40 "$log"
    status=1
    continue
  fi
  done_line=$(grep -E "^#[0-9]+[[:space:]]+DONE" "$log" | tail -1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$done_line")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$done_line")
  echo "fuzz_$name: $execs executions in $(( $(date +%s) - t1 )) s, cov: $cov ft: $ft, no crash"
done
exit $status
