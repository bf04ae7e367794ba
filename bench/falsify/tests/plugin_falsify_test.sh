#!/bin/sh
# `finhil bench falsify` on controllers the bench did not design (docs/falsify.md "Controllers the bench
# did not design"). Usage:
#   plugin_falsify_test.sh FINHIL PD_PLUGIN BUILTIN_PLUGIN plugin    in process, no bus: exit codes 1 / 0 / 2, the
#        "declared, not derived" marks (console, falsify.json, falsify.html), worst.yaml replayable (absolute library),
#        --objective criteria for a plugin without a declared certificate, -j 1 / -j 2 the same evaluations
#   plugin_falsify_test.sh FINHIL PD_PLUGIN BUILTIN_PLUGIN confirm   --confirm of a plugin's worst case on the bench
#        (finhil-controller loads the plugin; lockstep; DDS domain 167, udp port 45650): agrees with the in-process value
#   plugin_falsify_test.sh FINHIL PD_PLUGIN BUILTIN_PLUGIN external  inside tools/netns/confine.sh: the Python SDK's
#        PD on the bus (udp port 45660, DDS domain 168), a declared-broken certificate: falsified (exit 1) in 4 bench-run
#        evaluations, -j 2 ignored with a message, falsify.json lists the bench runs; the kept claim: exit 0, and
#        --confirm re-runs its worst case on the bench: the same robustness
set -u
FINHIL=$1
PD=$2
BUILTIN=$3
MODE=$4
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$ROOT"
PY=/usr/bin/python3
T=$(mktemp -d /tmp/finhil_falsify_plugin.XXXXXX)
sdk_pid=""
cleanup() { [ -n "$sdk_pid" ] && kill "$sdk_pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$T"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
expect_rc() {  # expect_rc WANT DESC CMD...
  want=$1; desc=$2; shift 2
  "$@" >"$T/out" 2>"$T/err"; rc=$?
  [ "$rc" = "$want" ] || { cat "$T/out" "$T/err"; fail "$desc: exit $rc, expected $want"; }
}
[ -f "$PD" ] || fail "no pd plugin at $PD"
SUITE=$T/falsify_plugin_test.yaml
sed -e "s#@SOURCE_DIR@#$ROOT#g" -e "s#@PD_PLUGIN@#$PD#g" -e "s#@BUILTIN_PLUGIN@#$BUILTIN#g" \
  bench/falsify/tests/data/falsify_plugin_test.yaml >"$SUITE"

case "$MODE" in
plugin)
  # A claim the PD does not keep: falsified, marked declared.
  expect_rc 1 "broken claim" "$FINHIL" bench falsify "$SUITE" --scenario pd_claim_broken --search vertices --out "$T/b" -q
  cat "$T/out"
  grep -q "FALSIFIED" "$T/out" || fail "broken claim: no FALSIFIED"
  grep -q "controller plugin (in process), certificate declared, not derived" "$T/out" || fail "console: not marked declared"
  grep -q "declared (not derived) bound 0.05 deg" "$T/out" || fail "console: no declared bound"
  grep -q "certificate declared, not derived" "$T/b/falsify.html" || fail "falsify.html: not marked declared"
  grep -q "expect: fail" "$T/b/worst.yaml" || fail "worst.yaml: not expect: fail"
  grep -q "\"library\": \"$PD\"" "$T/b/worst.yaml" || { cat "$T/b/worst.yaml"; fail "worst.yaml: library not absolute"; }
  expect_rc 0 "worst.yaml checks" "$FINHIL" scenario check "$T/b/worst.yaml"
  $PY - "$T/b/falsify.json" <<'PY' || fail "falsify.json"
import json, sys
j = json.load(open(sys.argv[1]))
c = j["controller"]
assert c["kind"] == "plugin" and c["certificate"] == "declared, not derived" and c["evaluated"].startswith("in process"), c
assert j["falsified"] is True and j["worst"]["robustness"] < 0, j["worst"]
assert len(j["evaluations_list"]) == 6
PY
  # The same PD with a claim it keeps: not falsified.
  expect_rc 0 "kept claim" "$FINHIL" bench falsify "$SUITE" --scenario pd_claim_kept --search vertices --out "$T/k" -q
  grep -q "not falsified within the budget" "$T/out" || fail "kept claim: not 'not falsified'"
  # No declared certificate: the certificate objective is refused at check time, nothing written.
  expect_rc 2 "no claim, certificate objective" "$FINHIL" bench falsify "$SUITE" --scenario pd_no_claim --out "$T/n"
  grep -q "declares no certificate" "$T/err" || { cat "$T/err"; fail "no claim: message does not say it declares none"; }
  grep -q "use --objective criteria" "$T/err" || fail "no claim: message does not say to use --objective criteria"
  [ ! -e "$T/n" ] || fail "no claim: output written"
  # … and --objective criteria works for it (the PD's default gains miss the 0.2 deg RMS criterion).
  expect_rc 1 "no claim, criteria" "$FINHIL" bench falsify "$SUITE" --scenario pd_no_claim --objective criteria \
    --search random --out "$T/c1" -q
  grep -q "worst criterion rms_fin_error_deg_max" "$T/out" || { cat "$T/out"; fail "criteria: worst criterion"; }
  expect_rc 1 "no claim, criteria, -j 2" "$FINHIL" bench falsify "$SUITE" --scenario pd_no_claim --objective criteria \
    --search random -j 2 --out "$T/c2" -q
  $PY - "$T/c1/falsify.json" "$T/c2/falsify.json" <<'PY' || fail "-j 1 / -j 2 differ"
import json, sys
a, b = (json.load(open(p))["evaluations_list"] for p in sys.argv[1:3])
key = lambda e: (e["robustness"], e.get("parameters"), e.get("criteria"))
assert [key(e) for e in a] == [key(e) for e in b], "evaluations differ between -j 1 and -j 2"
PY
  echo "PASS (plugin)"
  ;;
confirm)
  expect_rc 1 "confirm" "$FINHIL" bench falsify "$SUITE" --scenario pd_claim_broken --search vertices --out "$T/cf" \
    --confirm --domain 167 --can-port 45650 -q
  cat "$T/out"
  grep -q "confirm: in-process" "$T/out" || fail "confirm: no comparison line"
  grep -q "(agree" "$T/out" || { cat "$T/err"; fail "confirm: bench and in-process robustness disagree"; }
  [ -f "$T/cf/confirm/report.json" ] || fail "confirm: no bench report"
  $PY - "$T/cf/confirm/report.json" <<'PY' || fail "confirm: the bench run is not a plugin run with its declared certificate"
import json, sys
r = json.load(open(sys.argv[1]))["runs"][0]
assert r["controller"] == "plugin", r["controller"]
assert r["certificate"]["origin"] == "declared", r["certificate"]
assert r["verdict"] == "FAIL", r["verdict"]
PY
  echo "PASS (confirm)"
  ;;
external)
  port=45660
  export FINHIL_DDS_DOMAIN=168
  XS=bench/falsify/tests/data/falsify_external_test.yaml
  $PY tools/controller_sdk/examples/pd.py --port "$port" --summary "$T/sdk.json" --ready-file "$T/ready" 2>"$T/sdk.log" &
  sdk_pid=$!
  i=0
  while [ ! -f "$T/ready" ]; do
    i=$((i + 1)); [ $i -le 300 ] || { cat "$T/sdk.log"; fail "the SDK controller did not start"; }
    kill -0 "$sdk_pid" 2>/dev/null || { cat "$T/sdk.log"; fail "the SDK controller exited"; }
    sleep 0.1
  done
  t0=$(date +%s.%N)
  expect_rc 1 "external, broken claim" "$FINHIL" bench falsify "$XS" --scenario sdk_pd_declared_broken --search random \
    -j 2 --out "$T/x" --can-port "$port" -q
  t1=$(date +%s.%N)
  cat "$T/out" "$T/err"
  grep -q "\-j 2 ignored" "$T/err" || fail "external: -j 2 not reported as ignored"
  grep -q "FALSIFIED" "$T/out" || fail "external: not falsified"
  grep -q "external controller (profile python_pd_declared_broken): every evaluation a bench run, certificate declared, not derived" \
    "$T/out" || fail "external: console does not say how it ran"
  $PY - "$T/x/falsify.json" "$t0" "$t1" <<'PY' || fail "external: falsify.json"
import json, os, sys
j = json.load(open(sys.argv[1]))
c = j["controller"]
assert c["kind"] == "external" and c["certificate"] == "declared, not derived" and c["evaluated"].startswith("bench"), c
ev = j["evaluations_list"]
assert len(ev) == 4, len(ev)
for e in ev:
    d = e["bench_run_dir"]
    assert os.path.isfile(os.path.join(d, "timeseries.csv")) and os.path.isfile(os.path.join(d, "run.json")), d
    assert json.load(open(os.path.join(d, "run.json")))["controller_kind"] == "external", d
assert j["falsified"] is True and j["worst"]["robustness"] < 0, j["worst"]
wall = float(sys.argv[3]) - float(sys.argv[2])
print("external: %d bench-run evaluations in %.1f s (%.2f s per evaluation)" % (len(ev), wall, wall / len(ev)))
PY
  grep -q "profile: \"$ROOT/tools/controller_sdk/tests/python_pd_declared_broken.yaml\"" "$T/x/worst.yaml" \
    || { cat "$T/x/worst.yaml"; fail "worst.yaml does not reach the external profile"; }
  # The kept claim: not falsified; --confirm re-runs its worst case on the bench (no in-process replay exists).
  expect_rc 0 "external, kept claim" "$FINHIL" bench falsify "$XS" --scenario sdk_pd_declared_kept --search random \
    --budget 2 --out "$T/xk" --can-port "$port" --confirm -q
  grep -q "not falsified within the budget" "$T/out" || { cat "$T/out"; fail "external, kept claim"; }
  grep "confirm:" "$T/out"
  grep -q "confirm: search evaluation (a bench run) .*replay of worst.yaml n/a.*(agree" "$T/out" \
    || { cat "$T/out" "$T/err"; fail "external --confirm: the bench re-run does not agree"; }
  echo "PASS (external)"
  ;;
*) fail "unknown mode $MODE" ;;
esac
