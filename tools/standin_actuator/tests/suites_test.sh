#!/usr/bin/env bash
# A shipped suite, unchanged, against the stand-in actuator (real time; the nodes request SCHED_FIFO 80 + mlockall,
# the stand-in SCHED_FIFO 5, each where permitted). Run inside tools/netns/confine.sh (python-can joins its group
# on the default-route interface).
#   suites_test.sh FINHIL_EXE SUITE_FILE DDS_DOMAIN UDP_PORT
# Checks
#  predict: `finhil actuator check PROFILE SUITE` lists exactly what `finhil bench run SUITE --actuator PROFILE`
#           does: the same run ids run, the same run ids skipped with the same reasons (the bench's json-lines
#           events run_start / run_skipped), and at least one run.
#  expect:  every run that ran met its expect (report.json), in real time (plan.json time_mode), judged by the
#           suite's criteria for an external actuator (plan.json criteria = criteria_by_target.external).
# A host stall of the shared VM (1.5-20 ms) can break one run's timing criteria: a missed expect gets a second
# attempt with a fresh stand-in; a regression fails both. A prediction mismatch fails at once. A missed expect
# prints the run's sensor->amplifier latency (tools/rt_latency.py): p50 near 1 ms means the controller acted one
# period late, which puts robust_output into a +-10 V limit cycle on the stand-in (docs/scenarios.md).
set -u
. "$(dirname "$0")/wait_ready.sh"
FINHIL=$1 SUITE=$2 DOMAIN=$3 PORT=$4
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
tmp=$(mktemp -d /tmp/finhil-suites.XXXXXX)
standin_pid=""
cleanup() { [ -n "$standin_pid" ] && kill "$standin_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
PROFILE="$tmp/standin.yaml"
sed "s/:43113?/:$PORT?/" config/actuators/standin.yaml >"$PROFILE"
grep -q ":$PORT?" "$PROFILE" || { echo "FAIL: could not put the stand-in profile on port $PORT"; exit 1; }

"$FINHIL" actuator check "$PROFILE" "$SUITE" >"$tmp/check.out" 2>"$tmp/check.err"
rc=$?
[ "$rc" = 0 ] || { echo "FAIL: finhil actuator check exit $rc"; cat "$tmp/check.err"; exit 1; }
tail -1 "$tmp/check.out"

attempt() {  # attempt N → 0 when every run met its expect; exit 1 at once on a prediction mismatch
  local n=$1 out="$tmp/run-$1" rc
  rm -f "$tmp/ready"
  $PY tools/standin_actuator/standin_actuator.py --port "$PORT" --fifo 5 --duration 150 \
    --summary "$tmp/standin-$n.json" --ready-file "$tmp/ready" 2>>"$tmp/standin.log" &
  standin_pid=$!
  wait_ready "$tmp/ready" "$standin_pid" || { echo "FAIL: the stand-in did not finish booting"; cat "$tmp/standin.log"; exit 1; }
  "$FINHIL" bench run "$SUITE" --actuator "$PROFILE" -o "$out" --domain "$DOMAIN" --progress json-lines \
    --format json,md --startup-timeout 60 >"$out.jsonl" 2>"$out.err"
  rc=$?
  kill "$standin_pid" 2>/dev/null; wait "$standin_pid" 2>/dev/null; standin_pid=""
  echo "attempt $n: finhil bench exit $rc"
  $PY - "$tmp/check.out" "$out" "$SUITE" "$rc" <<'PYEOF'
import glob, json, os, re, subprocess, sys, yaml
check_out, out, suite_file, rc = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
# what actuator check predicts: "run  ID [...]" / "skip  ID: reason"
pred_run, pred_skip = [], {}
for line in open(check_out):
    m = re.match(r"^(run|skip|error)  (.*)$", line.rstrip("\n"))
    if not m:
        continue
    kind, rest = m.groups()
    if kind == "run":
        pred_run.append(rest.split()[0])
    elif kind == "skip":
        rid, _, why = rest.partition(": ")
        pred_skip[rid] = why
    else:
        print("FAIL: actuator check reports a contradiction:", line.strip()); sys.exit(2)
# what bench run did
did_run, did_skip = [], {}
for line in open(out + ".jsonl"):
    try:
        e = json.loads(line)
    except ValueError:
        continue
    if e.get("event") == "run_start":
        did_run.append(e["run_id"])
    elif e.get("event") == "run_skipped":
        did_skip[e["run_id"]] = e["reason"]
print("predicted: %d run, %d skipped; bench run: %d run, %d skipped" %
      (len(pred_run), len(pred_skip), len(did_run), len(did_skip)))
bad = []
if not pred_run:
    bad.append("actuator check predicts no run at all")
if sorted(pred_run) != sorted(did_run):
    bad.append("run ids differ: only predicted %s, only run %s" %
               (sorted(set(pred_run) - set(did_run)), sorted(set(did_run) - set(pred_run))))
if pred_skip != did_skip:
    for rid in sorted(set(pred_skip) | set(did_skip)):
        if pred_skip.get(rid) != did_skip.get(rid):
            bad.append("skip of %s: predicted %r, bench %r" % (rid, pred_skip.get(rid), did_skip.get(rid)))
if bad:
    for b in bad: print("FAIL (prediction):", b)
    sys.exit(2)
# every run met its expect, in real time, with the external target's criteria
suite = yaml.safe_load(open(suite_file))
ext = (suite.get("defaults", {}).get("criteria_by_target") or {}).get("external") or {}
rep_path = os.path.join(out, "report.json")
if not os.path.exists(rep_path):
    print("FAIL: no report.json (bench exit %d)" % rc); sys.exit(1)
rep = json.load(open(rep_path))
runs = {r["run_id"]: r for r in rep["runs"]}
missed = []
for rid in did_run:
    r = runs.get(rid)
    if r is None:
        missed.append(rid + ": not in report.json"); continue
    plan = json.load(open(os.path.join(r["run_dir"], "plan.json"))) if os.path.isabs(r["run_dir"]) else \
        json.load(open(os.path.join(out, r["run_dir"], "plan.json")))
    m = r["metrics"]
    print("  %-32s %-20s expect %-8s rms %.4f peak %.4f deg, misses %d" %
          (r["scenario"], r["verdict"], r["expect"], m.get("rms_fin_error_deg") or -1,
           m.get("peak_fin_error_deg") or -1, m.get("deadline_misses") or 0))
    if plan["time_mode"] != "realtime":
        bad.append("%s ran %s, not in real time" % (rid, plan["time_mode"]))
    for k, v in ext.items():
        if v is not None and plan["criteria"].get(k) != v:
            bad.append("%s: plan.json criteria %s = %r, the suite's external value is %r" %
                       (rid, k, plan["criteria"].get(k), v))
    if not r["met_expect"]:
        # sensor->amplifier latency on the bus: p50 near one period means the controller acted on the previous
        # tick's sample (its cycle woke before the actuator's POT arrived), a delay the designs do not include
        lat = subprocess.run([sys.executable, "tools/rt_latency.py", os.path.join(r["run_dir"], "can.log")],
                             capture_output=True, text=True).stdout.strip().splitlines()
        lat = json.loads(lat[-1]) if lat and lat[-1].startswith("{") else {}
        missed.append("%s: %s, expected %s (%s); sensor->amplifier p50 %s us" %
                      (rid, r["verdict"], r["expect"], "; ".join(r.get("reasons", []))[:300], lat.get("p50_us", "?")))
for st in glob.glob(os.path.join(out, "*", "*", "*", "status.json")):
    for node in json.load(open(st)).get("nodes", []):
        if node.get("realtime"):
            print("  realtime refused (%s): %s" % (node.get("node_name"), node.get("realtime")))
if bad:
    for b in bad: print("FAIL:", b)
    sys.exit(2)
for x in missed: print("missed expect:", x)
sys.exit(1 if missed else 0)
PYEOF
}
attempt 1; rc=$?
[ "$rc" = 0 ] && { echo "PASS: $SUITE on the stand-in: actuator check predicted bench run, every run met its expect"; exit 0; }
[ "$rc" = 2 ] && { echo "FAIL: $SUITE on the stand-in"; exit 1; }
echo "attempt 1 missed an expect; one more attempt (a single host stall must not fail the test, a regression fails both)"
attempt 2; rc=$?
[ "$rc" = 0 ] && { echo "PASS on attempt 2: $SUITE on the stand-in met every expect"; exit 0; }
echo "FAIL: $SUITE on the stand-in missed its expects in both attempts"
exit 1
