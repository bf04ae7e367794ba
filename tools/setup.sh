#!/usr/bin/env bash
# Install every Debian package finhil needs, only what is missing (idempotent).
# Usage: tools/setup.sh        (as root, or with sudo available)
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git clang libclang-rt-14-dev
  # libraries
  libeigen3-dev libboost-dev libboost-system-dev libyaml-cpp-dev nlohmann-json3-dev
  libcli11-dev libspdlog-dev libgtest-dev libgmock-dev libbenchmark-dev
  libnlopt-cxx-dev  # finhil bench falsify --search nlopt:ALG
  # DDS
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  cyclonedds-dev cyclonedds-tools
  rt-tests  # cyclictest: tools/rt-compare.sh
  # CAN tooling and Python side (tests use Debian's /usr/bin/python3)
  can-utils python3 python3-can python3-canmatrix python3-msgpack python3-numpy python3-yaml python3-jsonschema
  # network namespaces, captures, report rendering
  iproute2 tcpdump chromium
  libjs-dygraphs  # interactive plots inlined into report.html (reports/src/html.cpp)
  # run.mcap: zstd chunks (finhil::mcap) and the independent reader in the tests (tools/mcap-check/, npm below)
  libzstd-dev nodejs
)

# tools/mcap-check/: @mcap/core and Foxglove's OMG IDL/CDR decoder, pinned by its package-lock.json (npm ci).
# Idempotent: nothing to do while node_modules matches the lock (a stamp). Offline-tolerant: when npm cannot
# reach the registry setup only warns, and the run.mcap test skips (exit 77) with a message.
mcap_check_npm() {
  local dir stamp sudo=""
  dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/mcap-check"
  stamp="$dir/node_modules/.finhil-lock"
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  if ! command -v npm >/dev/null 2>&1; then  # Debian's nodejs ships without npm (NodeSource's bundles it)
    echo "setup: installing npm"
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends npm ||
      { echo "setup: warning: npm not available: tools/mcap-check not installed (the run.mcap test skips)"; return 0; }
  fi
  if [ -f "$stamp" ] && cmp -s "$stamp" "$dir/package-lock.json"; then
    echo "setup: tools/mcap-check npm packages present"
    return 0
  fi
  echo "setup: npm ci in tools/mcap-check"
  if (cd "$dir" && timeout 300 npm ci --no-audit --no-fund --prefer-offline --loglevel=error); then
    cp "$dir/package-lock.json" "$stamp"
  else
    echo "setup: warning: npm ci failed (offline?): tools/mcap-check not installed (the run.mcap test skips)"
  fi
}

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  mcap_check_npm
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
mcap_check_npm
