#!/usr/bin/env bash
# End to end: an EXTERNAL controller under test on the bus — the Python SDK's example PD
# (tools/controller_sdk/examples/pd.py, profile config/controllers/python_pd.yaml) — driven by `finhil bench run`,
# which starts finhil-plant only. Run inside tools/netns/confine.sh (python-can joins on the default route).
#   external_test.sh FINHIL_EXE lockstep|realtime|faults|prerun
#  lockstep: tools/controller_sdk/tests/paper_external.yaml (the paper suite's 4 scenarios, lockstep): every run
#            completes and passes its criteria, records complete (2000 truth + 2000 bus-telemetry rows, can.log,
#            design.json kind external, run.json controller_kind external), the report names the controller
#            "external"; scenarios/paper.yaml itself with --controller-profile is refused at check time (exit 2,
#            certificate criteria without a declared certificate), nothing run; declared.yaml: a declared
#            certificate the PD keeps passes, one it does not keep fails, both marked "declared, not derived".
#  realtime: paper_external_realtime.yaml (the paper suite's 4 scenarios in real time, the SDK on its own clock):
#            every run completes and meets the paper thresholds; records complete; the SDK served 4 runs.
#  faults:   stops answering (real time) → ERROR "plant safe state: watchdog"; bad CRCs (lockstep) → ERROR
#            "plant safe state: watchdog … failed the E2E check"; answers late (lockstep) → ERROR "controller
#            timeout at tick 500"; drives the fin into its end stop → ERROR "plant safe state: end stop"; never a
#            stall (each bench ends well inside its timeout).
#  fin_cmd:  fin_cmd_paths.yaml: built-in controllers (robust full state, PID) with the reference from the plan
#            and from FIN_CMD on the bus (reference_source: fin_cmd): every run passes; the FIN_CMD runs carry
#            true fin angles differ by < 0.01 deg at any tick (FIN_CMD quantisation: angle LSB 0.0014 deg, the
#            rate and the differenced acceleration feed forward; measured 0.0025 full state, 0.0074 PID) and their
#            RMS errors by < 2 % (measured 0.2-0.3 %), but not by 0 (FIN_CMD was used).
#  probe:    `finhil controller probe` against the SDK PD: K1-K8 pass (exit 0); --passive sends nothing and
#            passes K1-K2; with no controller on the bus the probe fails K1 (exit 1); a builtin profile is refused
#            (exit 2).
#  plugin:   a profile of kind plugin (the built-in controllers' plugin library, controller pid) maps onto controller
#            name `plugin` + params library/controller: the paper PID scenario passes, run.json controller_kind
#            plugin, plan.json carries the profile (test finhil_controller_profile_plugin; skips without the library).
#  prerun:   no heartbeat → aborted "prerun_controller_heartbeat"; Amp_Enable = 1 before the run → aborted
#            "prerun_controller_enabled_early"; the plant never started its ticks.
set -u
FINHIL=$1
WHAT=$2
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
T=tools/controller_sdk/tests
tmp=$(mktemp -d /tmp/finhil-external.XXXXXX)
sdk_pid=""
cleanup() { [ -n "$sdk_pid" ] && kill "$sdk_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
case "$WHAT" in
  lockstep) dom=210; port=45300 ;; realtime) dom=212; port=45310 ;; faults) dom=214; port=45320 ;;
  prerun) dom=216; port=45330 ;; fin_cmd) dom=218; port=45340 ;; probe) dom=219; port=45350 ;; plugin) dom=217; port=45360 ;; *) echo "unknown case $WHAT"; exit 2 ;;
esac
export FINHIL_DDS_DOMAIN=$dom
start_sdk() {  # start_sdk NAME [ARGS...]
  local name=$1; shift
  rm -f "$tmp/ready"
  $PY tools/controller_sdk/examples/pd.py --port "$port" --summary "$tmp/$name.sdk.json" --ready-file "$tmp/ready" \
      --verbose "$@" 2>"$tmp/$name.sdk.log" &
  sdk_pid=$!
  for _ in $(seq 300); do [ -f "$tmp/ready" ] && return 0; kill -0 "$sdk_pid" 2>/dev/null || break; sleep 0.1; done
  bad "the SDK controller did not start"; cat "$tmp/$name.sdk.log"; exit 1
}
stop_sdk() { kill "$sdk_pid" 2>/dev/null; wait "$sdk_pid" 2>/dev/null; sdk_pid=""; }
bench() {  # bench OUT SUITE [ARGS...]  → exit code on stdout
  local out=$1 suite=$2; shift 2
  timeout 170 "$FINHIL" bench run "$suite" -o "$out" --can-port "$port" --progress plain --format json,md \
      --startup-timeout 60 "$@" >"$out.out" 2>&1
  echo $?
}
check_records() {  # check_records OUT SUITE NRUNS
  $PY - "$@" <<'PYEOF'
import csv, glob, json, os, sys
out, suite, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
ok = True
rep = json.load(open(out + "/report.json"))
runs = rep["runs"]
if len(runs) != n: print("FAIL: %d runs in the report, expected %d" % (len(runs), n)); ok = False
for r in runs:
    m = r["metrics"]
    print("  %-28s %-5s rms %.4f deg  peak %.4f deg  sat %.3f  bus %.1f %%  controller %s" % (
        r["scenario"], r["verdict"], m["rms_fin_error_deg"] or -1, m["peak_fin_error_deg"] or -1,
        m["saturation_fraction"] or 0, m["bus_load_percent"] or -1, r["controller"]))
    if r["verdict"] != "PASS" or not r["met_expect"]: print("FAIL: %s: %s %s" % (r["run_id"], r["verdict"], r["reasons"])); ok = False
    if r["controller"] != "external": print("FAIL: the report does not say the controller was external"); ok = False
for d in glob.glob("%s/%s/*/*/" % (out, suite)):
    for f in ("plan.json", "design.json", "timeseries.csv", "can.log", "status.json", "run.json"):
        if not os.path.exists(d + f): print("FAIL: missing", d + f); ok = False
    run = json.load(open(d + "run.json"))
    if run.get("controller_kind") != "external" or run.get("controller_profile") != "python_pd":
        print("FAIL: run.json", run); ok = False
    if json.load(open(d + "design.json")).get("kind") != "external": print("FAIL: design.json kind"); ok = False
    plan = json.load(open(d + "plan.json"))
    n_ticks = round(plan["duration_s"] / plan["control_period_s"])
    rows = list(csv.DictReader(l for l in open(d + "timeseries.csv") if not l.startswith("#")))
    truth = sum(1 for r in rows if r["theta_L_rad"] != "")
    tel = sum(1 for r in rows if r["u_c_V"] != "")
    print("  %s: %d rows, truth %d, bus telemetry %d of %d ticks" % (run["scenario"], len(rows), truth, tel, n_ticks))
    if truth != n_ticks: print("FAIL: truth incomplete"); ok = False
    if plan["time_mode"] == "lockstep" and tel != n_ticks: print("FAIL: bus telemetry incomplete"); ok = False
    if plan["time_mode"] == "realtime" and tel < 0.95 * n_ticks: print("FAIL: bus telemetry < 95 %"); ok = False
    if not any("telemetry from the CAN log" in s for s in json.load(open(d + "status.json"))["stop_reasons"]):
        print("FAIL: status.json does not say where the telemetry came from"); ok = False
sys.exit(0 if ok else 1)
PYEOF
}
run_reason() {  # run_reason OUT SUITE → "outcome|reason" of the single run
  $PY -c 'import glob,json,sys; r=json.load(open(glob.glob(sys.argv[1]+"/"+sys.argv[2]+"/*/*/run.json")[0])); print(r["outcome"]+"|"+r["reason"])' "$1" "$2"
}

if [ "$WHAT" = lockstep ]; then
  start_sdk ok
  rc=$(bench "$tmp/ls" $T/paper_external.yaml)
  echo "lockstep paper_external: finhil bench exit $rc"; tail -8 "$tmp/ls.out"
  [ "$rc" = 0 ] || bad "bench exit $rc (expected 0: every run met its expect)"
  check_records "$tmp/ls" paper_external 4 || fail=1
  # the paper suite itself: the full-state scenario's certificate criteria need a certificate → exit 2
  rc=$(bench "$tmp/paper" scenarios/paper.yaml --controller-profile config/controllers/python_pd.yaml)
  echo "scenarios/paper.yaml with the python_pd profile: exit $rc"; cat "$tmp/paper.out"
  [ "$rc" = 2 ] || bad "paper.yaml with an external controller without certificate: exit $rc, expected 2"
  grep -q "paper_robust_full_state.*certificate criteria (entered_certificate, margin_min, certified_bound_deg_max).*declares no certificate" "$tmp/paper.out" \
    || bad "no check-time message naming the certificate criteria"
  [ ! -d "$tmp/paper" ] || bad "the refused suite created its output directory"
  # a declared certificate (profile certificate block): kept → PASS, broken claim → FAIL; "declared, not derived"
  rc=$(bench "$tmp/decl" $T/declared.yaml)
  echo "declared certificates: finhil bench exit $rc"; tail -4 "$tmp/decl.out"
  [ "$rc" = 0 ] || bad "declared.yaml: exit $rc (expected 0: both runs met their expect)"
  $PY - "$tmp/decl" <<'PYEOF' || fail=1
import json, sys
rep = json.load(open(sys.argv[1] + "/report.json"))
ok = True
for r in rep["runs"]:
    c = r["certificate"]
    print("  %s: %s (expect %s), certificate %s origin %s declared %s, bound %.4f deg, margin %s" % (
        r["scenario"], r["verdict"], r["expect"], c["kind"], c["origin"], c["declared"], c["bound_fin_deg"],
        r["stability"].get("margin")))
    want = "PASS" if r["scenario"] == "declared_kept" else "FAIL"
    if r["verdict"] != want or not r["met_expect"] or c["origin"] != "declared" or not c["declared"]:
        print("FAIL:", r["run_id"], r["reasons"]); ok = False
md = open(sys.argv[1] + "/summary.md").read()
if "declared, not derived" not in md: print("FAIL: summary.md does not mark the certificate declared, not derived"); ok = False
sys.exit(0 if ok else 1)
PYEOF
  stop_sdk
  $PY -c 'import json,sys; s=json.load(open(sys.argv[1])); print("sdk:", {k: s[k] for k in ("runs","lockstep_ticks","amp_frames","ramp_downs","e2e_errors")}); sys.exit(0 if s["runs"] == 6 and s["lockstep_ticks"] == 12000 and s["e2e_errors"] == 0 else 1)' "$tmp/ok.sdk.json" || bad "SDK summary"
fi

if [ "$WHAT" = realtime ]; then
  start_sdk rt --fifo 5
  rc=$(bench "$tmp/rt" $T/paper_external_realtime.yaml)
  echo "realtime: finhil bench exit $rc"; tail -5 "$tmp/rt.out"
  [ "$rc" = 0 ] || bad "bench exit $rc"
  check_records "$tmp/rt" paper_external_rt 4 || fail=1
  stop_sdk
  $PY -c 'import json,sys; s=json.load(open(sys.argv[1])); print("sdk:", {k: s[k] for k in ("runs","realtime_cycles","amp_frames","ramp_downs")}); sys.exit(0 if s["runs"] >= 4 and s["realtime_cycles"] > 4 * 1500 else 1)' "$tmp/rt.sdk.json" || bad "SDK summary"
fi

if [ "$WHAT" = faults ]; then
  # 1. stops answering (real time, 0.5 s into the run): the plant's watchdog → safe state → ERROR
  start_sdk stop --misbehave stop-answering@0.5
  t0=$(date +%s.%N); rc=$(bench "$tmp/stop" $T/faults_realtime.yaml); t1=$(date +%s.%N)
  stop_sdk
  r=$(run_reason "$tmp/stop" external_faults_realtime); echo "stops answering: exit $rc, $r ($(echo "$t1 - $t0" | bc) s)"
  case "$r" in error\|*"plant safe state: watchdog: no valid amplifier frame"*) ;; *) bad "stops answering: $r" ;; esac
  # 2. bad CRCs (lockstep, from t = 0.5 s): the answers are rejected, the plant's watchdog (virtual time) trips
  start_sdk crc --misbehave bad-crc@0.5
  rc=$(bench "$tmp/crc" $T/faults_lockstep.yaml)
  stop_sdk
  r=$(run_reason "$tmp/crc" external_faults_lockstep); echo "bad CRCs: exit $rc, $r"
  case "$r" in error\|*"plant safe state: watchdog: no valid amplifier frame ("*"failed the E2E check: wrong CRC"*"at t=0.52"*) ;;
    *) bad "bad CRCs: $r" ;; esac
  # 3. answers late (lockstep, tick 500 answered 0.6 s late; deadline 0.2 s): controller timeout at tick 500
  start_sdk late --misbehave late@0.5=0.6
  t0=$(date +%s.%N); rc=$(bench "$tmp/late" $T/faults_lockstep.yaml); t1=$(date +%s.%N)
  stop_sdk
  r=$(run_reason "$tmp/late" external_faults_lockstep); echo "late: exit $rc, $r ($(echo "$t1 - $t0" | bc) s)"
  case "$r" in error\|*"controller timeout at tick 500: no AMP_CMD(500) within 200 ms of SYNC(500)"*) ;; *) bad "late: $r" ;; esac
  # 4. drives the fin into its end stop (2 V from t = 0.2 s, end stops on): the plant's own interlock
  start_sdk drive --misbehave drive@0.2=2
  rc=$(bench "$tmp/drive" $T/faults_end_stop.yaml)
  stop_sdk
  r=$(run_reason "$tmp/drive" external_faults_end_stop); echo "end stop: exit $rc, $r"
  case "$r" in error\|*"plant safe state: end stop at t="*) ;; *) bad "end stop: $r" ;; esac
  for o in stop crc late drive; do
    $PY -c 'import json,sys; r=json.load(open(sys.argv[1]+"/report.json"))["runs"][0]; print("  report %s: verdict %s, met expect %s" % (sys.argv[2], r["verdict"], r["met_expect"])); sys.exit(0 if r["verdict"] == "ERROR" and r["met_expect"] else 1)' "$tmp/$o" "$o" || bad "$o: verdict"
  done
fi

if [ "$WHAT" = prerun ]; then
  start_sdk nohb --misbehave no-heartbeat
  rc=$(bench "$tmp/nohb" $T/faults_lockstep.yaml)
  stop_sdk
  r=$(run_reason "$tmp/nohb" external_faults_lockstep); echo "no heartbeat: exit $rc, $r"
  case "$r" in aborted\|*"prerun_controller_heartbeat: no controller on udp://"*) ;; *) bad "no heartbeat: $r" ;; esac
  start_sdk early --misbehave enable-early
  rc=$(bench "$tmp/early" $T/faults_lockstep.yaml)
  stop_sdk
  r=$(run_reason "$tmp/early" external_faults_lockstep); echo "enable early: exit $rc, $r"
  case "$r" in aborted\|*"prerun_controller_enabled_early"*) ;; *) bad "enable early: $r" ;; esac
  for o in nohb early; do
    $PY -c 'import json,sys; s=json.load(open(sys.argv[1])); print("  sdk %s: lockstep ticks %d" % (sys.argv[2], s["lockstep_ticks"])); sys.exit(0 if s["lockstep_ticks"] == 0 else 1)' "$tmp/$o.sdk.json" "$o" || bad "$o: the plant ran ticks although the pre-run check failed"
  done
fi
if [ "$WHAT" = fin_cmd ]; then
  rc=$(bench "$tmp/fc" $T/fin_cmd_paths.yaml)
  echo "fin_cmd paths: finhil bench exit $rc"; tail -6 "$tmp/fc.out"
  [ "$rc" = 0 ] || bad "bench exit $rc"
  $PY - "$tmp/fc" <<'PYEOF' || fail=1
import csv, glob, json, math, sys
out = sys.argv[1]
def series(scen):
    d = glob.glob(out + "/fin_cmd_paths/%s/*/" % scen)[0]
    rows = [r for r in csv.DictReader(l for l in open(d + "timeseries.csv") if not l.startswith("#"))]
    return d, [float(r["theta_L_rad"]) for r in rows]
rep = {r["scenario"]: r for r in json.load(open(out + "/report.json"))["runs"]}
ok = True
for c in ("full_state", "pid"):
    (da, a), (db, b) = series(c + "_plan"), series(c + "_fin_cmd")
    dmax = max(abs(x - y) for x, y in zip(a, b)) * 180 / math.pi
    ra, rb = rep[c + "_plan"]["metrics"]["rms_fin_error_deg"], rep[c + "_fin_cmd"]["metrics"]["rms_fin_error_deg"]
    log = open(db + "logs/controller.log").read()
    print("  %s: plan rms %.5f deg, fin_cmd rms %.5f deg (%.2f %%), max |theta_L difference| %.2e deg, %d/%d ticks"
          % (c, ra, rb, 100 * (rb - ra) / ra, dmax, len(a), len(b)))
    if len(a) != 2000 or len(b) != 2000: ok = False; print("FAIL: incomplete")
    if dmax > 1e-2: ok = False; print("FAIL: the two reference paths differ by more than FIN_CMD quantisation explains")
    if abs(rb - ra) > 0.02 * ra: ok = False; print("FAIL: RMS differs by more than 2 %")
    if dmax == 0.0: ok = False; print("FAIL: identical: FIN_CMD was not used")
for r in rep.values():
    if r["verdict"] != "PASS": ok = False; print("FAIL:", r["run_id"], r["verdict"], r["reasons"])
sys.exit(0 if ok else 1)
PYEOF
fi
if [ "$WHAT" = probe ]; then
  uri="udp://239.74.163.2:$port?iface=127.0.0.1"
  start_sdk probe
  "$FINHIL" controller probe config/controllers/python_pd.yaml --bus "$uri" >"$tmp/probe.out" 2>&1; rc=$?
  cat "$tmp/probe.out"
  [ "$rc" = 0 ] || bad "probe against the SDK PD: exit $rc"
  for k in K1 K2 K3 K4 K5 K6 K7 K8; do grep -q "^  ok   $k " "$tmp/probe.out" || bad "probe: $k did not pass"; done
  "$FINHIL" controller probe config/controllers/python_pd.yaml --bus "$uri" --passive >"$tmp/passive.out" 2>&1; rc=$?
  cat "$tmp/passive.out"
  [ "$rc" = 0 ] || bad "passive probe: exit $rc"
  grep -q "K3" "$tmp/passive.out" && bad "the passive probe played the actuator"
  stop_sdk
  "$FINHIL" controller probe config/controllers/python_pd.yaml --bus "$uri" --passive >"$tmp/none.out" 2>&1; rc=$?
  cat "$tmp/none.out"
  [ "$rc" = 1 ] || bad "probe with no controller on the bus: exit $rc, expected 1"
  grep -q "^  FAIL K1 " "$tmp/none.out" || bad "no controller: K1 did not fail"
  "$FINHIL" controller probe config/controllers/pid.yaml >"$tmp/builtin.out" 2>&1; rc=$?
  [ "$rc" = 2 ] || bad "probe of a builtin profile: exit $rc, expected 2"
  "$FINHIL" controller check config/controllers/python_pd.yaml scenarios/paper.yaml >"$tmp/check.out" 2>&1; rc=$?
  cat "$tmp/check.out"
  [ "$rc" = 2 ] || bad "controller check python_pd paper.yaml: exit $rc, expected 2 (certificate criteria)"
  grep -q "^error  paper_robust_full_state" "$tmp/check.out" || bad "controller check: no error line for the full-state run"
fi
if [ "$WHAT" = plugin ]; then
  lib=$(cd "$(dirname "$FINHIL")/.." && pwd)/lib/libfinhil_builtin_plugin.so
  [ -f "$lib" ] || { echo "SKIP: $lib not built"; exit 77; }
  printf 'schema: finhil.controller/1\nname: builtin_pid_plugin\nkind: plugin\nlibrary: %s\nparams: {controller: pid}\n' "$lib" >"$tmp/plugin_pid.yaml"
  sed "s|controller: {profile: ../../../config/controllers/python_pd.yaml}|controller: {profile: $tmp/plugin_pid.yaml}|; s|suite: paper_external_rt|suite: plugin_profile|; s|time_mode: realtime|time_mode: lockstep|; s|../../../config|$ROOT/config|" \
      $T/paper_external_realtime.yaml >"$tmp/plugin_suite.yaml"
  rc=$(bench "$tmp/pl" "$tmp/plugin_suite.yaml")
  echo "plugin profile: finhil bench exit $rc"; tail -4 "$tmp/pl.out"
  [ "$rc" = 0 ] || bad "bench exit $rc"
  $PY - "$tmp/pl" <<'PYEOF' || fail=1
import glob, json, sys
d = glob.glob(sys.argv[1] + "/plugin_profile/*/*/")[0]
run, plan = json.load(open(d + "run.json")), json.load(open(d + "plan.json"))
r = json.load(open(sys.argv[1] + "/report.json"))["runs"][0]
print("  run.json controller_kind %s profile %s; plan controller %s %s; verdict %s rms %.4f" % (
    run.get("controller_kind"), run.get("controller_profile"), plan["controller"]["name"],
    {p["key"]: p["value"] for p in plan["controller"]["params"]}, r["verdict"], r["metrics"]["rms_fin_error_deg"]))
ok = run.get("controller_kind") == "plugin" and plan["controller"]["name"] == "plugin" and r["verdict"] == "PASS"
ok = ok and any(p["key"] == "library" for p in plan["controller"]["params"]) and plan["controller_profile"]["kind"] == "plugin"
sys.exit(0 if ok else 1)
PYEOF
fi
[ $fail = 0 ] && echo "external_test $WHAT: OK" || echo "external_test $WHAT: FAILED"
exit $fail
