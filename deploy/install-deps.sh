#!/usr/bin/env bash
# Installs exactly what granular's build and tests need on Debian 12. Idempotent:
# packages already present are skipped, so a second run does nothing.
# Usage: sudo deploy/install-deps.sh        (GRANULAR_WITH_LAMMPS=1 also installs LAMMPS)
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libboost1.81-dev libboost-json1.81-dev libboost-url1.81-dev   # Boost.JSON/URL/Asio/Beast
  libeigen3-dev                                                 # Levenberg-Marquardt, small linear algebra
  libsqlite3-dev sqlite3                                        # the store
  libssl-dev                                                    # SHA-256 of job identities (libcrypto)
  libcli11-dev                                                  # command-line parsing
  libgtest-dev libgmock-dev googletest                          # unit and physics tests
  libbenchmark-dev                                              # micro-benchmarks
  libplplot-dev                                                 # SVG charts (svg device ships in libplplot17)
  libomp-dev                                                    # OpenMP runtime headers
  python3 python3-numpy                                         # example script, test helpers
  python3-jsonschema                                            # integration responses against the OpenAPI document
  python3-venv python3-pip python3-setuptools                   # the Python client package and its test
  util-linux                                                    # `script` for pty tests, flock
  slurm-wlm munge                                               # the Slurm executor's integration test
  chromium chromium-driver python3-selenium                     # the dashboard's browser test
  clang libclang-rt-14-dev                                      # libFuzzer targets (tests/fuzz/run.sh)
  systemd                                                       # systemd-analyze verify of deploy/granulard.service
)
# the dashboard's three.js (npm ci --prefix server/web): Debian's node and npm, unless a node
# with its npm is there already (NodeSource's nodejs ships npm and conflicts with Debian's)
if ! command -v npm >/dev/null 2>&1; then
  packages+=(nodejs npm)
fi
if [[ "${GRANULAR_WITH_LAMMPS:-0}" == 1 ]]; then
  packages+=(lammps openmpi-bin)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: everything is installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
