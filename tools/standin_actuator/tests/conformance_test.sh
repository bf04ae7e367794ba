#!/usr/bin/env bash
# The vendor conformance test (tools/standin_actuator/conformance.py) against the stand-in actuator: all checks
# pass on a healthy stand-in; a stuck potentiometer fails C11, a 14-bit potentiometer mounted 2 deg off fails
# C12 under the default declaration and passes with --pot-bits 14 --pot-offset-deg -2.
# Run inside tools/netns/confine.sh (python-can joins its multicast group on the default-route interface).
#   conformance_test.sh PYTHON
set -u
. "$(dirname "$0")/wait_ready.sh"
PY=${1:-/usr/bin/python3}
cd "$(dirname "$0")/../../.."
ready=$(mktemp -u /tmp/finhil-standin-ready.XXXXXX)
out=$(mktemp /tmp/finhil-conformance.XXXXXX)
pid=""
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -f "$ready" "$out"' EXIT
fail=0
conform() {  # conform WANT_RC GREP STANDIN_ARGS -- CONFORMANCE_ARGS
  local want=$1 pattern=$2; shift 2
  local sargs=() cargs=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do sargs+=("$1"); shift; done
  [ $# -gt 0 ] && shift
  cargs=("$@")
  rm -f "$ready"
  "$PY" tools/standin_actuator/standin_actuator.py --fifo 5 --duration 60 --ready-file "$ready" "${sargs[@]}" &
  pid=$!
  wait_ready "$ready" "$pid" || { echo "FAIL: the stand-in did not finish booting"; exit 1; }
  "$PY" tools/standin_actuator/conformance.py --slack-s 0.02 "${cargs[@]}" >"$out" 2>&1
  local rc=$?
  kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; pid=""
  cat "$out"
  if [ "$rc" != "$want" ] || ! grep -qE -- "$pattern" "$out"; then
    echo "FAIL: stand-in ${sargs[*]:-healthy} / conformance ${cargs[*]:-}: exit $rc (want $want), pattern '$pattern'"
    fail=1
  else
    echo "ok:   stand-in ${sargs[*]:-healthy} / conformance ${cargs[*]:-}: exit $rc, '$pattern'"
  fi
}
conform 0 "15/15 checks passed" --
conform 1 "FAIL +C11 .*POT stuck within 1 LSB" --misbehave stuck-pot@0 --
conform 1 "FAIL +C12" --param pot_bits=14 --param pot_mount_offset_deg=2 --
conform 0 "PASS +C12" --param pot_bits=14 --param pot_mount_offset_deg=2 -- --pot-bits 14 --pot-offset-deg -2
exit $fail
