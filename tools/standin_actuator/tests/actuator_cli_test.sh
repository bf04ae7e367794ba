#!/usr/bin/env bash
# `finhil actuator check|probe` against the shipped profiles and the stand-in actuator.
# Run inside tools/netns/confine.sh (python-can joins its multicast group on the default-route interface).
#   actuator_cli_test.sh FINHIL_EXE
# Checks: check → 0 (runs/skips with reasons), 2 (bad profile, unknown bus, contradiction);
#         probe → 0 against a healthy stand-in, 1 with the right pre-run stop reason against a misbehaving one
#         (enabled at start, no heartbeat, bad CRCs, no actuator at all). probe never enables the amplifier.
set -u
. "$(dirname "$0")/wait_ready.sh"
FINHIL=$1
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
tmp=$(mktemp -d /tmp/finhil-actcli.XXXXXX)
standin_pid=""
cleanup() { [ -n "$standin_pid" ] && kill "$standin_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
fail=0
expect_rc() {  # expect_rc WANT WHAT CMD...
  local want=$1 what=$2; shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
  if [ "$rc" != "$want" ]; then
    echo "FAIL: $what: exit $rc, want $want"; sed 's/^/    /' "$tmp/out" "$tmp/err" | head -20; fail=1
  else echo "ok:   $what (exit $rc)"; fi
}
expect_text() {  # expect_text TEXT WHAT  (in the last command's stdout+stderr)
  if ! grep -qF -- "$1" "$tmp/out" "$tmp/err"; then echo "FAIL: $2: no '$1' in the output"; fail=1
  else echo "ok:   $2"; fi
}
port=43191
uri="udp://239.74.163.2:$port?iface=127.0.0.1"
start_standin() {
  rm -f "$tmp/ready"
  $PY tools/standin_actuator/standin_actuator.py --port $port --duration 60 --ready-file "$tmp/ready" "$@" 2>"$tmp/standin.err" &
  standin_pid=$!
  wait_ready "$tmp/ready" "$standin_pid" || { echo "FAIL: the stand-in did not finish booting"; cat "$tmp/standin.err"; exit 1; }
}
stop_standin() { kill "$standin_pid" 2>/dev/null; wait "$standin_pid" 2>/dev/null; standin_pid=""; }

# ---- check
# paper.yaml follows the target (real time here); certificate.yaml pins lockstep (emulator-only).
expect_rc 0 "check standin vs actuator_swap + paper + certificate" "$FINHIL" actuator check standin scenarios/actuator_swap.yaml scenarios/paper.yaml scenarios/certificate.yaml
expect_text "skip  load_step_needs_rig" "a commanded load is skipped without a load rig"
expect_text "run  paper_pid-000-819e42a1 [realtime, follows the target, criteria criteria_by_target.external]" "an unpinned scenario follows the target, judged by the external criteria"
expect_text "skip  full_state_default-000-caa5319c: actuator 'standin' lacks lockstep (time_mode lockstep is emulator-only" "pinned lockstep runs are skipped with the reason"
expect_text "6 run, 6 skipped, 0 contradictions" "counts"
expect_rc 0 "check emulator vs actuator_swap" "$FINHIL" actuator check emulator scenarios/actuator_swap.yaml
expect_text "3 run, 0 skipped" "the emulator runs everything"
printf 'kind: external\nbus: "vcan://x"\n' >"$tmp/unknown_bus.yaml"
expect_rc 2 "check: unknown bus" "$FINHIL" actuator check "$tmp/unknown_bus.yaml"
expect_text "unknown_bus.yaml:2:6: bus: got 'vcan://x'" "message names file, line, key, value"
printf 'kind: external\nbus: socketcan:can0\nsafety: {soft_limit_deg: [1\n' >"$tmp/syntax.yaml"
expect_rc 2 "check: profile does not parse" "$FINHIL" actuator check "$tmp/syntax.yaml"
expect_text "YAML syntax error" "syntax message"
expect_rc 2 "check: profile contradicts the scenario" "$FINHIL" actuator check standin tools/standin_actuator/tests/contradiction_suite.yaml
expect_text "beyond the soft limit 28 deg" "contradiction message"
expect_rc 2 "check: no such profile" "$FINHIL" actuator check no_such_profile

# ---- probe (never sends: the stand-in must count no AMP_CMD)
expect_rc 1 "probe with no actuator on the bus" "$FINHIL" actuator probe standin --bus "$uri" --seconds 0.4
expect_text "prerun_bus_silent" "bus silent reason"
start_standin --summary "$tmp/healthy.json"
expect_rc 0 "probe healthy stand-in" "$FINHIL" actuator probe standin --bus "$uri" --seconds 0.5
expect_text "pre-run checks passed" "all checks pass"
expect_rc 0 "probe --json" "$FINHIL" actuator probe standin --bus "$uri" --seconds 0.3 --json
$PY -c "import json,sys; j=json.load(open('$tmp/out')); assert j['ok'] and len(j['checks'])==9 and j['pot_frames']>100, j" \
  && echo "ok:   probe JSON" || { echo "FAIL: probe JSON"; fail=1; }
stop_standin
$PY -c "import json; s=json.load(open('$tmp/healthy.json')); assert s['amp_frames']==0, s['amp_frames']" \
  && echo "ok:   probe sent no AMP_CMD" || { echo "FAIL: probe sent AMP_CMD frames"; fail=1; }
for case in "enabled-at-start:prerun_amplifier_enabled" "no-heartbeat:prerun_no_heartbeat" "bad-crc@+0:FAIL e2e_clean"; do
  mis=${case%%:*}; why=${case##*:}
  start_standin --misbehave "$mis"
  expect_rc 1 "probe stand-in with $mis" "$FINHIL" actuator probe standin --bus "$uri" --seconds 0.5
  expect_text "$why" "pre-run refuses with $why"
  stop_standin
done
exit $fail
