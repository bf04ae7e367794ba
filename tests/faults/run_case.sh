#!/usr/bin/env bash
# One case of the fault campaign (campaign.py). Usage: run_case.sh FINHIL WORKDIR CASE [env FINHIL_FAULTS=1]
# With the gate "env FINHIL_FAULTS=1" the case runs only when FINHIL_FAULTS=1 is set (else skip, 77).
set -euo pipefail
FINHIL=$1 WORK=$2 CASE=$3
if [ "${4:-}" = env ] && [ "${FINHIL_FAULTS:-0}" != 1 ]; then
  echo "fault campaign case $CASE: opt-in, set FINHIL_FAULTS=1 (docs/reliability.md)"
  exit 77
fi
[ "$(id -u)" = 0 ] || { echo "fault campaign: needs root (mount, signals to the nodes)"; exit 77; }
exec /usr/bin/python3 "$(dirname "$0")/campaign.py" "$FINHIL" "$WORK" "$CASE"
