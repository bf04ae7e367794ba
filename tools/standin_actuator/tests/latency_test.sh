#!/usr/bin/env bash
# The loop latency (AMP_CMD on the bus → the application the actuator echoes in ACT_APPLIED) and the report of a
# pre-run fault reset, against the stand-in actuator in real time (docs/actuator-contract.md §Loop latency).
# Run inside tools/netns/confine.sh (python-can joins its group on the default-route interface).
#   latency_test.sh FINHIL_EXE CASE DDS_DOMAIN UDP_PORT
# Cases:
#  conformance: conformance.py C13 passes on the healthy stand-in and fails on late-apply@0 (5 ms), exit 1.
#  healthy:     one bench run (tools/standin_actuator/tests/latency_suite.yaml): status.json loop_latency echoed,
#               the implicit loop_latency_ms_max (1 ms, one control period) holds, no reason names loop latency,
#               report.json metrics, report.html and summary.md show the loop latency.
#  late:        late-apply@0: the run is a FAIL whose reason names loop_latency_ms_max with the measured p99
#               (>= 4.5 ms); the bench exits 1.
#  fault_reset: latched-fault with safety.fault_reset: true: the run completes and report.json's fault_resets,
#               report.html and summary.md say when, which fault (St_WatchdogTripped) and how long until Disabled.
set -u
. "$(dirname "$0")/wait_ready.sh"
FINHIL=$1 CASE=$2 DOMAIN=$3 PORT=$4
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
tmp=$(mktemp -d /tmp/finhil-latency.XXXXXX)
standin_pid=""
cleanup() { [ -n "$standin_pid" ] && kill "$standin_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
export FINHIL_DDS_DOMAIN=$DOMAIN
SUITE=tools/standin_actuator/tests/latency_suite.yaml
start_standin() {  # start_standin [ARGS...]
  rm -f "$tmp/ready"
  $PY tools/standin_actuator/standin_actuator.py --port "$PORT" --fifo 5 --duration 120 --summary "$tmp/standin.json" \
    --ready-file "$tmp/ready" "$@" 2>>"$tmp/standin.log" &
  standin_pid=$!
  wait_ready "$tmp/ready" "$standin_pid" || { bad "the stand-in did not finish booting"; cat "$tmp/standin.log"; exit 1; }
}
stop_standin() { kill "$standin_pid" 2>/dev/null; wait "$standin_pid" 2>/dev/null; standin_pid=""; }
profile() {  # profile [SED_EXPR...]: the stand-in profile on this test's port
  local f="$tmp/standin_$PORT.yaml"
  sed "s/:43113?/:$PORT?/" config/actuators/standin.yaml >"$f"
  for e in "$@"; do sed -i "$e" "$f"; done
  echo "$f"
}
bench() {  # bench OUT PROFILE → exit code
  "$FINHIL" bench run "$SUITE" --actuator "$2" -o "$1" --progress plain --format json,md,html --startup-timeout 60 \
    >"$1.out" 2>&1
  echo $?
}
# verify OUT CASE: the records and reports of the one run
verify() {
  $PY - "$@" <<'PYEOF'
import glob, json, math, sys
out, case = sys.argv[1:3]
runs = glob.glob(out + "/latency/*/*/run.json")
if len(runs) != 1:
    print("FAIL: %d run records" % len(runs)); print(open(out + ".out").read()[-2500:]); sys.exit(1)
run = json.load(open(runs[0])); status = json.load(open(runs[0].replace("run.json", "status.json")))
rep = json.load(open(out + "/report.json"))["runs"][0]
md, html = open(out + "/summary.md").read(), open(out + "/report.html").read()
lat = status.get("loop_latency") or {}
crit = [c for c in rep["criteria"] if c["name"] == "loop_latency_ms_max"]
reasons = " | ".join(rep.get("reasons", []))
print("  outcome %s, verdict %s, loop latency %s" % (run["outcome"], rep["verdict"], {k: lat.get(k) for k in ("echoed", "p50_ms", "p99_ms", "max_ms")}))
print("  reasons: %s" % reasons[:400])
ok = True
def need(cond, msg):
    global ok
    if not cond: print("FAIL: " + msg); ok = False
if case in ("healthy", "late"):
    need(lat.get("echoed", 0) >= 500, "status.json loop_latency: fewer than 500 echoed commands")
    need(len(crit) == 1 and crit[0].get("implicit") and abs(crit[0]["limit"] - 1.0) < 1e-9,
         "report.json: no implicit loop_latency_ms_max of 1 ms")
    need(rep["metrics"].get("loop_latency_p99_ms") == lat.get("p99_ms"), "report.json metrics differ from status.json")
    need("Actuator loop latency" in md and "loop latency" in html, "summary.md / report.html do not show the loop latency")
if case == "healthy":
    need(run["outcome"] == "completed", "outcome %s" % run["outcome"])
    need(crit and crit[0]["passed"] and lat["p99_ms"] <= 1.0, "loop latency p99 %s ms > 1 ms" % lat.get("p99_ms"))
    need("loop_latency" not in reasons, "a reason names the loop latency")
if case == "late":
    need(rep["verdict"] in ("FAIL", "ERROR", "fail", "error"), "verdict %s" % rep["verdict"])
    need(lat.get("p99_ms") is not None and lat["p99_ms"] >= 4.5, "p99 %s ms, want >= 4.5 (5 ms late)" % lat.get("p99_ms"))
    need("loop_latency_ms_max: loop_latency_p99_ms = " in reasons and " violated" in reasons,
         "the FAIL reason does not name loop_latency_ms_max with the measured value")
if case == "fault_reset":
    fr = rep.get("fault_resets") or []
    need(run["outcome"] == "completed", "outcome %s" % run["outcome"])
    need(len(fr) == 1, "report.json fault_resets: %s" % fr)
    if fr:
        f = fr[0]
        need("St_WatchdogTripped" in f.get("fault", ""), "the fault is not named: %s" % f.get("fault"))
        d = f.get("disabled_after_ms")
        need(d is not None and 0 <= d <= 100, "disabled_after_ms %s" % d)
        need(f.get("reset_frames", 0) >= 1 and f.get("at", "").endswith("Z"), "reset frames / time: %s" % f)
        print("  fault reset: %s" % f)
    need("fault reset" in html and "Amp_FaultReset" in md and "St_WatchdogTripped" in md,
         "report.html / summary.md do not show the fault reset")
sys.exit(0 if ok else 1)
PYEOF
}
case "$CASE" in
  conformance)
    for mis in healthy late; do
      if [ $mis = healthy ]; then start_standin; else start_standin --misbehave late-apply@0; fi
      $PY tools/standin_actuator/conformance.py --port "$PORT" --slack-s 0.02 >"$tmp/conf_$mis.out" 2>&1
      rc=$?
      stop_standin
      grep -E "C13|checks passed" "$tmp/conf_$mis.out"
      if [ $mis = healthy ]; then
        [ $rc = 0 ] && grep -q "PASS  C13" "$tmp/conf_$mis.out" || bad "healthy stand-in: exit $rc, C13 not passed"
      else
        [ $rc = 1 ] && grep -qE "FAIL  C13 .*loop latency p50 [4-9]\.[0-9]+ ms" "$tmp/conf_$mis.out" ||
          bad "late-apply: exit $rc, C13 did not fail with a ~5 ms latency"
      fi
    done ;;
  healthy|late|fault_reset)
    args=() prof=$(profile)
    [ "$CASE" = late ] && args=(--misbehave late-apply@0)
    if [ "$CASE" = fault_reset ]; then args=(--misbehave latched-fault); prof=$(profile 's/^safety:$/safety:\n  fault_reset: true/'); fi
    start_standin "${args[@]}"
    rc=$(bench "$tmp/$CASE" "$prof")
    stop_standin
    echo "  finhil bench exit $rc"
    verify "$tmp/$CASE" "$CASE" || fail=1
    if [ "$CASE" = late ] && [ "$rc" != 1 ]; then bad "bench exit $rc, want 1 (a run did not meet its expect)"; fi ;;
  *) echo "unknown case $CASE"; exit 2 ;;
esac
exit $fail
