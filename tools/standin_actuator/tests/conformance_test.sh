#!/usr/bin/env bash
# The vendor conformance test (tools/standin_actuator/conformance.py) against the stand-in actuator.
# Run inside tools/netns/confine.sh (python-can joins its multicast group on the default-route interface).
#   conformance_test.sh PYTHON
set -u
. "$(dirname "$0")/wait_ready.sh"
PY=${1:-/usr/bin/python3}
cd "$(dirname "$0")/../../.."
ready=$(mktemp -u /tmp/finhil-standin-ready.XXXXXX)
"$PY" tools/standin_actuator/standin_actuator.py --fifo 5 --duration 60 --ready-file "$ready" &
pid=$!
trap 'kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -f "$ready"' EXIT
wait_ready "$ready" "$pid" || { echo "FAIL: the stand-in did not finish booting"; exit 1; }
"$PY" tools/standin_actuator/conformance.py --slack-s 0.02
