#!/usr/bin/env bash
# The README's two commands.
#   tools/bootstrap.sh run   — install what is missing, build, run the default scenario suite end to end
#   tools/bootstrap.sh test  — install what is missing, build, run every test
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
mode="${1:-}"
case "$mode" in run|test) ;; *) echo "usage: tools/bootstrap.sh run|test" >&2; exit 2;; esac

tools/setup.sh
cmake --preset default
cmake --build --preset default -j "$(nproc)"

if [ "$mode" = test ]; then
  ctest --preset default -j "$(nproc)"
else
  tools/run-main.sh "${@:2}"
fi
