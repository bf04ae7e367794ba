#!/usr/bin/env bash
# The bench's reaction to the stand-in actuator's sensor misbehaviours (docs/actuator-contract.md §9, §10).
# Run inside tools/netns/confine.sh (python-can joins its group on the default-route interface).
#   sensor_test.sh FINHIL_EXE CASE DDS_DOMAIN UDP_PORT
# Cases (each one bench run or a few, scenario tools/standin_actuator/tests/sensor_suite.yaml):
#  stuck:       stuck-pot@0.5 → aborted, "interlock: sensor_stuck" naming POT in run.json, status.json and the
#               report; the stand-in saw Amp_Enable = 0 within 0.4 s (1 deg of TACH motion + ramp + slack).
#  names:       clipped-tach from the start → aborted before enabling, "prerun_sensor_fault … TACH flags 0x4".
#  fault_reset: latched-fault: without safety.fault_reset the run is refused (prerun_actuator_fault); with it the
#               bench sends Amp_FaultReset, the stand-in reports Disabled, the run completes and run.json says so.
#  calibration: a 14-bit potentiometer and a pot mounted 2 deg off (Pot_Angle corrected): with the default
#               source (Pot_Angle) the run completes and the true fin angle averages to 0 (|mean| < 0.4 deg);
#               with sensor_source counts and the declared calibration (adc_bits 14, offset_deg -2) too; with
#               counts and a wrong calibration (12 bit) the run does not complete.
set -u
. "$(dirname "$0")/wait_ready.sh"
FINHIL=$1 CASE=$2 DOMAIN=$3 PORT=$4
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
tmp=$(mktemp -d /tmp/finhil-sensor.XXXXXX)
standin_pid=""
cleanup() { [ -n "$standin_pid" ] && kill "$standin_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
export FINHIL_DDS_DOMAIN=$DOMAIN
SUITE=tools/standin_actuator/tests/sensor_suite.yaml
profile() {  # profile NAME [YAML LINES...]: the stand-in profile on this test's port, plus extra keys
  local f="$tmp/$1.yaml"; shift
  sed "s/:43113?/:$PORT?/" config/actuators/standin.yaml >"$f"
  for l in "$@"; do printf '%s\n' "$l" >>"$f"; done
  echo "$f"
}
# merge nested keys by rewriting the potentiometer / safety maps of the copy (YAML flow maps on one line)
profile_with() {  # profile_with NAME SED_EXPR...
  local f; f=$(profile "$1"); shift
  for e in "$@"; do sed -i "$e" "$f"; done
  echo "$f"
}
start_standin() {  # start_standin SUMMARY [ARGS...]
  local summary=$1; shift
  rm -f "$tmp/ready"
  $PY tools/standin_actuator/standin_actuator.py --port "$PORT" --fifo 5 --duration 120 --summary "$summary" \
    --ready-file "$tmp/ready" "$@" 2>>"$tmp/standin.log" &
  standin_pid=$!
  wait_ready "$tmp/ready" "$standin_pid" || { bad "the stand-in did not finish booting"; cat "$tmp/standin.log"; exit 1; }
}
stop_standin() { kill "$standin_pid" 2>/dev/null; wait "$standin_pid" 2>/dev/null; standin_pid=""; }
bench() {  # bench OUT PROFILE → exit code
  "$FINHIL" bench run "$SUITE" --actuator "$2" -o "$1" --progress plain --format json,md --startup-timeout 60 \
    >"$1.out" 2>&1
  echo $?
}
# check OUT SUMMARY WANT_OUTCOME TEXT [BOUND_S] [MEAN_MAX_DEG]: one run; outcome, reason text in run.json,
# status.json and summary.md, the stand-in's disable latency, the true mean fin angle
check() {
  $PY - "$@" <<'PYEOF'
import glob, json, sys
out, summ, want, text = sys.argv[1:5]
bound = float(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[5] else None
mean_max = float(sys.argv[6]) if len(sys.argv) > 6 and sys.argv[6] else None
runs = glob.glob(out + "/sensors/*/*/run.json")
if len(runs) != 1:
    print("FAIL: %d run records" % len(runs)); print(open(out + ".out").read()[-2500:]); sys.exit(1)
run = json.load(open(runs[0])); status = json.load(open(runs[0].replace("run.json", "status.json")))
s = json.load(open(summ))
reason = run.get("reason", ""); stops = " | ".join(status.get("stop_reasons", []))
print("  outcome %s, reason: %s" % (run["outcome"], reason[:300]))
print("  stand-in: final %s, fault resets %s, true fin angle mean %s deg, disable latency %s s" % (
    s.get("final_state"), s.get("fault_resets"), s.get("true_fin_angle_mean_deg"), s.get("disable_latency_s")))
ok = True
wants = want.split("|")
if run["outcome"] not in wants: print("FAIL: outcome %s, want %s" % (run["outcome"], want)); ok = False
if text and text not in reason: print("FAIL: run.json reason lacks '%s'" % text); ok = False
if text and text.startswith("interlock") and text not in stops: print("FAIL: status.json stop_reasons lack it"); ok = False
if text and text.startswith("interlock") and text.split(": ")[1] not in open(out + "/summary.md").read():
    print("FAIL: summary.md does not show the stop reason"); ok = False
if bound is not None:
    lat = s.get("disable_latency_s")
    if lat is None or lat > bound: print("FAIL: amplifier not disabled within %.3f s (%s)" % (bound, lat)); ok = False
    if (s.get("disable_after_misbehave") or {}).get("by") != "amp_cmd": print("FAIL: not disabled by AMP_CMD"); ok = False
if mean_max is not None:
    m = s.get("true_fin_angle_mean_deg")
    if m is None or abs(m) > mean_max: print("FAIL: true fin angle mean %s deg, want |mean| <= %g" % (m, mean_max)); ok = False
sys.exit(0 if ok else 1)
PYEOF
}
one() {  # one TAG PROFILE WANT TEXT BOUND MEAN [STANDIN ARGS...]
  local tag=$1 prof=$2 want=$3 text=$4 bound=$5 mean=$6; shift 6
  echo "$tag:"
  start_standin "$tmp/$tag.json" "$@"
  local rc; rc=$(bench "$tmp/$tag" "$prof")
  stop_standin
  echo "  finhil bench exit $rc"
  check "$tmp/$tag" "$tmp/$tag.json" "$want" "$text" "$bound" "$mean" || fail=1
}

base=$(profile standin_$PORT)
case "$CASE" in
  stuck)
    one stuck "$base" "aborted|error" "interlock: sensor_stuck" 0.4 "" --misbehave stuck-pot@0.5
    grep -q "POT within 1 LSB" "$tmp"/stuck/sensors/*/*/run.json || bad "the reason does not name POT" ;;
  names)
    one names "$base" aborted "TACH flags 0x4" "" "" --misbehave clipped-tach@+0 ;;
  fault_reset)
    one refused "$base" aborted "prerun_actuator_fault" "" "" --misbehave latched-fault
    reset=$(profile_with reset_$PORT 's/^safety:$/safety:\n  fault_reset: true/')
    one reset "$reset" completed "Amp_FaultReset sent, it reported Disabled" "" "" --misbehave latched-fault ;;
  calibration)
    one angle14 "$base" completed "" "" 0.4 --param pot_bits=14 --param pot_mount_offset_deg=2
    counts=$(profile_with counts_$PORT 's/^potentiometer:$/sensor_source: counts\npotentiometer:\n  adc_bits: 14\n  offset_deg: -2/')
    one counts14 "$counts" completed "" "" 0.4 --param pot_bits=14 --param pot_mount_offset_deg=2
    wrong=$(profile_with wrong_$PORT 's/^potentiometer:$/sensor_source: counts\npotentiometer:/')
    one wrong12 "$wrong" "aborted|error" "" "" "" --param pot_bits=14 --param pot_mount_offset_deg=2 ;;
  *) echo "unknown case $CASE"; exit 2 ;;
esac
exit $fail
