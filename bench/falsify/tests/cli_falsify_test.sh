#!/bin/sh
# `finhil bench falsify` exit codes, outputs and rejected inputs. Usage: cli_falsify_test.sh FINHIL [confirm]
# With `confirm`: also re-run the worst case on the bench (real processes, lockstep; DDS domain 161, udp port 45610).
set -u
FINHIL=$1
MODE=${2:-}
SUITE=bench/falsify/tests/data/falsify_test.yaml
T=$(mktemp -d /tmp/finhil_falsify_cli.XXXXXX)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
expect_rc() {  # expect_rc WANT DESC CMD...
  want=$1; desc=$2; shift 2
  "$@" >"$T/out" 2>"$T/err"; rc=$?
  [ "$rc" = "$want" ] || { cat "$T/out" "$T/err"; fail "$desc: exit $rc, expected $want"; }
}

if [ "$MODE" = confirm ]; then
  expect_rc 0 "confirm" "$FINHIL" bench falsify "$SUITE" --scenario full_state_box_flow --search cmaes --budget 12 \
    --out "$T/c" --confirm --domain 161 --can-port 45610 -q
  grep -q "confirm: in-process" "$T/out" || fail "confirm: no comparison line"
  grep -q "(agree, bit for bit)" "$T/out" || { cat "$T/out"; fail "confirm: in-process and bench robustness not bit for bit"; }
  [ -f "$T/c/confirm/report.json" ] || fail "confirm: no bench report"
  echo "PASS (confirm)"
  exit 0
fi

# Bad search blocks: exit 2, file:line:col, nothing written.
cat >"$T/bad.yaml" <<YAML
suite: bad
scenarios:
  - name: s
    plant: {card: $(pwd)/config/plant/reference_fin.yaml}
    controller: {name: robust_full_state}
    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3}
    duration_s: 2.0
    search: {d1: [0.0, 0.1], d7: box, flow: {points: 0}, budget: 0}
YAML
expect_rc 2 "bad block" "$FINHIL" bench falsify "$T/bad.yaml" --scenario s --out "$T/o1"
grep -q "bad.yaml:8:[0-9]*: scenarios\[0\](s).search.d7" "$T/err" || { cat "$T/err"; fail "bad block: no file:line:col for d7"; }
grep -q "search.d1" "$T/err" || fail "bad block: bounds outside the box not reported"
grep -q "search.flow.points" "$T/err" || fail "bad block: k < 1 not reported"
grep -q "search.budget" "$T/err" || fail "bad block: budget 0 not reported"
[ ! -e "$T/o1" ] || fail "bad block: output written"
expect_rc 2 "scenario check of a bad block" "$FINHIL" scenario check "$T/bad.yaml"

expect_rc 2 "--budget 0" "$FINHIL" bench falsify "$SUITE" --scenario pid_box --objective criteria --budget 0 --out "$T/o2"
grep -q "budget" "$T/err" || fail "--budget 0: no message"
[ ! -e "$T/o2" ] || fail "--budget 0: output written"
expect_rc 2 "unknown search" "$FINHIL" bench falsify "$SUITE" --scenario pid_box --objective criteria --search bogus --out "$T/o3"
expect_rc 2 "PID, certificate objective" "$FINHIL" bench falsify "$SUITE" --scenario pid_box --out "$T/o4"
grep -q "has no certificate" "$T/err" || fail "PID: no message"
expect_rc 2 "no search block" "$FINHIL" bench falsify scenarios/paper.yaml --scenario paper_pid --out "$T/o5"
expect_rc 2 "unknown scenario" "$FINHIL" bench falsify "$SUITE" --scenario nope --out "$T/o6"

# Falsified: exit 1, worst.yaml expects fail and replays as a suite.
expect_rc 1 "PID vs robust RMS" "$FINHIL" bench falsify "$SUITE" --scenario pid_vs_robust_rms --objective criteria \
  --budget 10 -j 2 --out "$T/f"
grep -q "FALSIFIED" "$T/out" || fail "falsified run: no FALSIFIED"
grep -q "expect: fail" "$T/f/worst.yaml" || fail "worst.yaml: not expect: fail"
/usr/bin/python3 - "$T/f/falsify.json" <<'PY' || fail "falsify.json"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["evaluations"] == 10 and len(j["evaluations_list"]) == 10, j["evaluations"]
assert j["falsified"] and j["worst"]["robustness"] < 0
for e in j["evaluations_list"]:
    assert set(e["parameters"]) == {"d1", "d2", "U(t)[0]", "U(t)[1]", "U(t)[2]", "U(t)[3]"} and "wall_s" in e
PY
grep -q "<svg" "$T/f/falsify.html" || fail "falsify.html: no plot"
expect_rc 0 "worst.yaml check" "$FINHIL" scenario check "$T/f/worst.yaml"

# Several algorithms: one convergence curve and one falsify-<algo>.json each; a bad name in the list runs nothing.
expect_rc 0 "three searches" "$FINHIL" bench falsify "$SUITE" --scenario full_state_box_flow --search vertices,random,cmaes \
  --budget 10 --out "$T/m"
for a in vertices random cmaes; do [ -f "$T/m/falsify-$a.json" ] || fail "three searches: no falsify-$a.json"; done
[ "$(grep -c '<polyline' "$T/m/falsify.html")" = 3 ] || fail "three searches: not three curves"
expect_rc 2 "bad name in a list" "$FINHIL" bench falsify "$SUITE" --scenario full_state_box_flow --search cmaes,nlopt:DIRECT \
  --budget 4 --out "$T/m2"
[ ! -e "$T/m2" ] || fail "bad name in a list: output written"

# Not falsified within the budget: exit 0.
expect_rc 0 "full state, certificate" "$FINHIL" bench falsify "$SUITE" --scenario full_state_box_flow --budget 8 --out "$T/p"
grep -q "expect: pass" "$T/p/worst.yaml" || fail "worst.yaml: not expect: pass"
echo PASS
