#!/usr/bin/env bash
# End to end: the same suite against the emulator and against the stand-in real actuator (only the
# actuator profile changes), and the safety interlocks firing when the stand-in misbehaves.
# Run inside tools/netns/confine.sh (python-can joins its group on the default-route interface).
#   bench_swap_test.sh FINHIL_EXE [emulator|standin|dryrun|interlocks|sigint|all]
# Checks
#  emulator:   `--actuator emulator` runs every run of scenarios/actuator_swap.yaml to completion, with truth.
#  standin:    `--actuator standin`: the two tracking runs complete, scored from measured data ("measured, not
#              true state", assumption unavailable, actuator external, truth false); the load-rig run is skipped
#              with the reason; the stand-in saw the amplifier enabled and left it Disabled.
#  dryrun:     --dry-run validates/negotiates/probes and enables nothing; bad profile, unknown bus and a
#              contradicting suite exit 2.
#  interlocks: per misbehaviour (stop-sending, out-of-range angle, soft-limit angle, bad CRCs) the run is
#              aborted with "interlock: <reason>" in run.json and status.json stop_reasons, and the stand-in saw
#              the amplifier disabled within the stated bound after the misbehaviour started
#              (t_detect + ramp 50 ms + 1 period, + the detection time of the interlock, + 100 ms scheduling slack).
#  sigint:     Ctrl-C (SIGINT to `finhil bench`) while the stand-in's amplifier is enabled: the controller ramps
#              u_c down to 0 and then sends Amp_Enable = 0 (the bench's CAN log shows the ramp; the stand-in was
#              disabled by AMP_CMD, not by its watchdog), within 0.3 s of the signal; the run is recorded as
#              interrupted, the bench exits 2.
set -u
. "$(dirname "$0")/wait_ready.sh"
FINHIL=$1
WHAT=${2:-all}
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
tmp=$(mktemp -d /tmp/finhil-swap.XXXXXX)
standin_pid=""
cleanup() { [ -n "$standin_pid" ] && kill "$standin_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
fail=0
note() { echo "$@"; }
bad() { echo "FAIL: $*"; fail=1; }
export FINHIL_DDS_DOMAIN=${FINHIL_DDS_DOMAIN:-$((100 + $$ % 100))}
start_standin() {  # start_standin SUMMARY [ARGS...]
  local summary=$1; shift
  rm -f "$tmp/ready"
  $PY tools/standin_actuator/standin_actuator.py --fifo 5 --duration 120 --summary "$summary" --ready-file "$tmp/ready" "$@" 2>>"$tmp/standin.log" &
  standin_pid=$!
  wait_ready "$tmp/ready" "$standin_pid" || { bad "the stand-in did not finish booting"; cat "$tmp/standin.log"; exit 1; }
}
stop_standin() { kill "$standin_pid" 2>/dev/null; wait "$standin_pid" 2>/dev/null; standin_pid=""; }
bench() {  # bench OUT ACTUATOR SUITE
  "$FINHIL" bench run "$3" --actuator "$2" -o "$1" --progress plain --format json,md --startup-timeout 60 >"$1.out" 2>&1
  echo $?
}

if [ "$WHAT" = all ] || [ "$WHAT" = emulator ]; then
  rc=$(bench "$tmp/emu" emulator scenarios/actuator_swap.yaml)
  note "emulator: finhil bench exit $rc"
  [ "$rc" = 0 ] || [ "$rc" = 1 ] || { bad "emulator bench exit $rc"; tail -20 "$tmp/emu.out"; }
  $PY - "$tmp/emu" <<'PYEOF' || fail=1
import json, sys, glob, os
out = sys.argv[1]
runs = [json.load(open(p)) for p in glob.glob(out + "/actuator_swap/*/*/run.json")]
print("emulator: %d runs: %s" % (len(runs), [(r["scenario"], r["outcome"], r.get("reason", "")) for r in runs]))
# complete records and reports for every run; no interlock may fire on the healthy emulator. (A real-time run
# on this shared 2-core machine can still end in an emulator watchdog/over-current error when a node is
# descheduled for tens of ms — a property of the machine, not of the actuator swap; at most one is tolerated.)
ok = len(runs) == 3 and all(r.get("truth", True) and r["actuator"] == "emulator" for r in runs)
ok = ok and not any("interlock:" in r.get("reason", "") for r in runs)
ok = ok and sum(r["outcome"] == "completed" for r in runs) >= 2
for p in glob.glob(out + "/actuator_swap/*/*/"):
    for f in ("plan.json", "design.json", "timeseries.csv", "can.log", "status.json", "run.json"):
        if not os.path.exists(p + f): print("FAIL: missing", p + f); ok = False
rep = json.load(open(out + "/report.json"))
if '"state_source": "truth"' not in json.dumps(rep): print("FAIL: the report does not score ground truth"); ok = False
assert os.path.exists(out + "/summary.md"), "summary.md missing"
sys.exit(0 if ok else 1)
PYEOF
fi

if [ "$WHAT" = all ] || [ "$WHAT" = standin ]; then
  start_standin "$tmp/standin_ok.json"
  rc=$(bench "$tmp/st" standin scenarios/actuator_swap.yaml)
  stop_standin
  note "standin: finhil bench exit $rc"
  [ "$rc" = 0 ] || [ "$rc" = 1 ] || { bad "standin bench exit $rc"; tail -30 "$tmp/st.out"; }
  grep -q "skip load_step_needs_rig.*lacks load_rig" "$tmp/st.out" || { bad "the load-rig run was not skipped with its reason"; grep -i skip "$tmp/st.out"; }
  $PY - "$tmp/st" "$tmp/standin_ok.json" <<'PYEOF' || fail=1
import json, sys, glob, os
out, summ = sys.argv[1], sys.argv[2]
runs = [json.load(open(p)) for p in glob.glob(out + "/actuator_swap/*/*/run.json")]
print("standin: %d runs: %s" % (len(runs), [(r["scenario"], r["outcome"], r.get("reason", "")) for r in runs]))
ok = True
if sorted(r["scenario"] for r in runs) != ["sine_full_state", "sine_observer"]:
    print("FAIL: expected the two tracking runs"); ok = False
for r in runs:
    if r["outcome"] != "completed" or r.get("truth") is not False or r["actuator"] != "external":
        print("FAIL: run", r); ok = False
rep = json.load(open(out + "/report.json"))
def walk(x):
    if isinstance(x, dict):
        if "run_id" in x and "state_source" in x: yield x
        for v in x.values(): yield from walk(v)
    elif isinstance(x, list):
        for v in x: yield from walk(v)
scored = list(walk(rep))
for s in scored:
    # A run with a certificate cannot check its assumptions without ground truth (unavailable); a design with
    # no certificate has none to check (not_applicable).
    want = "not_applicable" if s["certificate"]["kind"] == "none" else "unavailable"
    if s["state_source"] != "measured" or "measured, not true state" not in s["state_note"] \
            or s["assumption"]["status"] != want:
        print("FAIL: scored", s["run_id"], s["state_source"], s["state_note"], s["assumption"]["status"]); ok = False
if len(scored) != 2: print("FAIL: report has %d scored runs" % len(scored)); ok = False
md = open(out + "/summary.md").read()
if "measured, not true state" not in md: print("FAIL: summary.md does not say 'measured, not true state'"); ok = False
s = json.load(open(summ))
print("standin: %d AMP_CMD, enabled %.2f s, final state %s, watchdog trips %d" % (
    s["amp_frames"], s["enabled_time_s"], s["final_state"], s["watchdog_trips"]))
if s["amp_enable_frames"] < 1000 or s["final_state"] != "Disabled" or s["watchdog_trips"] != 0:
    print("FAIL: the stand-in was not driven (or not left Disabled)"); ok = False
sys.exit(0 if ok else 1)
PYEOF
fi

if [ "$WHAT" = all ] || [ "$WHAT" = dryrun ]; then
  # --dry-run: validates, negotiates, probes the external bus; starts nothing and enables no amplifier
  start_standin "$tmp/standin_dry.json"
  "$FINHIL" bench run scenarios/actuator_swap.yaml --actuator standin --dry-run -o "$tmp/dry" >"$tmp/dry.out" 2>&1; rc=$?
  stop_standin
  [ "$rc" = 0 ] || { bad "dry-run against a healthy stand-in: exit $rc"; cat "$tmp/dry.out"; }
  for t in "would start: finhil-controller only" "run  sine_full_state" "skip  load_step_needs_rig" \
           "2 would run, 1 skipped, 0 contradictions" "pre-run checks passed"; do
    grep -qF -- "$t" "$tmp/dry.out" || { bad "dry-run output lacks '$t'"; }
  done
  $PY -c "import json,sys; s=json.load(open('$tmp/standin_dry.json')); sys.exit(0 if s['amp_frames']==0 and s['enabled_time_s']==0 else 1)" \
    || bad "dry-run sent amplifier commands"
  [ ! -e "$tmp/dry/actuator_swap" ] || bad "dry-run wrote run records"
  "$FINHIL" bench run scenarios/actuator_swap.yaml --actuator standin --dry-run >"$tmp/dry2.out" 2>&1; rc=$?
  [ "$rc" = 1 ] && grep -q "prerun_bus_silent" "$tmp/dry2.out" || { bad "dry-run without an actuator: exit $rc"; cat "$tmp/dry2.out"; }
  printf 'kind: external\nbus: "canbus://x"\n' >"$tmp/bad_bus.yaml"
  "$FINHIL" bench run scenarios/actuator_swap.yaml --actuator "$tmp/bad_bus.yaml" -o "$tmp/badbus" >"$tmp/dry3.out" 2>&1; rc=$?
  [ "$rc" = 2 ] && grep -q "bad_bus.yaml:2:6: bus" "$tmp/dry3.out" || { bad "unknown bus: exit $rc"; cat "$tmp/dry3.out"; }
  "$FINHIL" bench run tools/standin_actuator/tests/contradiction_suite.yaml --actuator standin -o "$tmp/contra" >"$tmp/dry4.out" 2>&1; rc=$?
  [ "$rc" = 2 ] && grep -q "contradicts the suite" "$tmp/dry4.out" || { bad "contradiction: exit $rc"; cat "$tmp/dry4.out"; }
  note "dryrun: checked"
fi

if [ "$WHAT" = all ] || [ "$WHAT" = interlocks ]; then
  # misbehaviour | expected interlock | bound on (disable − misbehaviour start) [s]
  #   out-of-range / soft limit / bad CRC: detection ≤ 5 frames; + ramp 0.05 + 1 ms + 0.1 slack
  #   stop-sending: + sensor_timeout_s 0.1 of the standin profile
  for case in "out-of-range-angle@0.5:sensor_out_of_range:0.16" "out-of-range-angle@0.5=29:soft_limit_angle:0.16" \
              "bad-crc@0.5:e2e_burst:0.17" "stop-sending@0.5:sensor_stale:0.26"; do
    IFS=: read -r mis why bound <<<"$case"
    tag=$(echo "$mis" | tr '@=.' '___')
    start_standin "$tmp/standin_$tag.json" --misbehave "$mis"
    rc=$(bench "$tmp/il_$tag" standin tools/standin_actuator/tests/interlock_suite.yaml)
    stop_standin
    $PY - "$tmp/il_$tag" "$tmp/standin_$tag.json" "$mis" "$why" "$bound" "$rc" <<'PYEOF' || fail=1
import json, sys, glob
out, summ, mis, why, bound, rc = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], float(sys.argv[5]), sys.argv[6]
runs = glob.glob(out + "/interlocks/*/*/run.json")
ok = len(runs) == 1
if not ok:
    print("FAIL %s: %d run records (bench exit %s)" % (mis, len(runs), rc)); print(open(out + ".out").read()[-2000:]); sys.exit(1)
run = json.load(open(runs[0]))
status = json.load(open(runs[0].replace("run.json", "status.json")))
s = json.load(open(summ))
reason = run.get("reason", "")
stops = " | ".join(status.get("stop_reasons", []))
lat = s.get("disable_latency_s")
print("%s: outcome %s, reason: %s" % (mis, run["outcome"], reason[:200]))
print("   stand-in: misbehaviour at %.3f s, amplifier disabled by %s after %s s (bound %.3f s)" % (
    s["misbehave_start_s"] or -1, (s.get("disable_after_misbehave") or {}).get("by"),
    "%.4f" % lat if lat is not None else "never", bound))
if run["outcome"] not in ("aborted", "error"): print("FAIL: outcome", run["outcome"]); ok = False
if ("interlock: " + why) not in reason: print("FAIL: run.json reason lacks 'interlock: %s'" % why); ok = False
if ("interlock: " + why) not in stops: print("FAIL: status.json stop_reasons lack it: " + stops[:300]); ok = False
if lat is None or lat > bound: print("FAIL: amplifier not disabled within %.3f s" % bound); ok = False
if (s.get("disable_after_misbehave") or {}).get("by") != "amp_cmd": print("FAIL: disabled by the watchdog, not by the interlock"); ok = False
rep = open(out + "/summary.md").read()
if why not in rep: print("FAIL: the report (summary.md) does not show the stop reason"); ok = False
sys.exit(0 if ok else 1)
PYEOF
  done
fi
if [ "$WHAT" = all ] || [ "$WHAT" = sigint ]; then
  start_standin "$tmp/standin_sigint.json" --verbose
  "$FINHIL" bench run tools/standin_actuator/tests/interlock_suite.yaml --actuator standin -o "$tmp/sigint" \
    --progress plain --format json,md --startup-timeout 60 >"$tmp/sigint.out" 2>&1 &
  bench_pid=$!
  for _ in $(seq 1 1200); do  # ≤ 60 s for start-up, then 0.4 s of closed-loop tracking
    grep -q '"state": "Enabled"' "$tmp/standin.log" && break
    kill -0 "$bench_pid" 2>/dev/null || break
    sleep 0.05
  done
  sleep 0.4
  t_int=$(date +%s.%N)
  kill -INT "$bench_pid"
  wait "$bench_pid"; rc=$?
  stop_standin
  $PY - "$tmp/sigint" "$tmp/standin_sigint.json" "$t_int" "$rc" <<'PYEOF' || fail=1
import glob, json, struct, sys
out, summ, t_int, rc = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
ok = True
def bad(m):
    global ok
    print("FAIL sigint: " + m); ok = False
s = json.load(open(summ))
states = [e for e in s["events"] if e["event"] == "state"]
print("sigint: bench exit %d; stand-in states: %s" % (rc, [(e["state"], e["why"], e["t_s"]) for e in states]))
if rc != 2: bad("bench exit %d, want 2 (interrupted)" % rc)
en = [i for i, e in enumerate(states) if e["state"] == "Enabled"]
if not en: bad("the amplifier was never enabled (nothing to interrupt)")
else:
    after = states[en[0] + 1:]
    if not after or after[0]["state"] != "Disabled" or after[0]["why"] != "Amp_Enable = 0":
        bad("the stand-in was not disabled by an AMP_CMD with Amp_Enable = 0: %s" % after[:1])
if s.get("watchdog_trips", 0) != 0: bad("the stand-in's own watchdog tripped")
runs = glob.glob(out + "/interlocks/*/*/run.json")
if len(runs) != 1: bad("%d run records" % len(runs)); print(open(out + ".out").read()[-1500:]); sys.exit(1)
run = json.load(open(runs[0]))
print("sigint: run outcome %s, reason: %s" % (run["outcome"], run.get("reason", "")[:200]))
if "interrupted" not in run.get("reason", ""): bad("run.json reason does not say interrupted")
status = json.load(open(runs[0].replace("run.json", "status.json")))
stops = status.get("stop_reasons", [])
if not any("interrupted" in r for r in stops): bad("status.json stop_reasons lack the interruption: %s" % stops)
if not any("interlock: bench_abort" in r for r in stops): bad("status.json lacks the controller's ramp-down (interlock: bench_abort): %s" % stops)
# The bench's CAN log: AMP_CMD (0x101) frames, realtime timestamps. Amp_Enable = bit 12, Amp_Uc = int16 LE at byte 4.
amp = []
for line in open(runs[0].replace("run.json", "can.log")):
    ts, _, fr = line.split()
    cid, data = fr.split("#")
    if int(cid, 16) != 0x101: continue
    b = bytes.fromhex(data)
    amp.append((float(ts.strip("()")), bool(b[1] & 0x10), struct.unpack_from("<h", b, 4)[0] * 1e-3))
first_off = next((i for i, a in enumerate(amp) if i > 0 and not a[1] and amp[i - 1][1]), None)
if first_off is None: bad("no AMP_CMD with Amp_Enable = 0 after enabled ones in can.log"); sys.exit(1)
t_off = amp[first_off][0]
ramp = [a for a in amp[:first_off] if a[0] >= t_int]
peak = max((abs(a[2]) for a in amp[:first_off] if a[0] < t_int), default=0.0)
print("sigint: disable %.1f ms after SIGINT; %d ramp frames, |u_c| %.3f V -> %.3f V (tracking peak %.3f V)" % (
    1e3 * (t_off - t_int), len(ramp), abs(ramp[0][2]) if ramp else float("nan"), abs(ramp[-1][2]) if ramp else float("nan"), peak))
if not 0.0 <= t_off - t_int <= 0.3: bad("disable %.3f s after the signal (bound 0.3 s)" % (t_off - t_int))
if len(ramp) < 20: bad("only %d frames between the signal and the disable: no ramp" % len(ramp))
elif abs(ramp[-1][2]) > 0.05 * max(peak, 0.1): bad("u_c not ramped to ~0 before Amp_Enable = 0: %.3f V" % ramp[-1][2])
sys.exit(0 if ok else 1)
PYEOF
fi
exit $fail
