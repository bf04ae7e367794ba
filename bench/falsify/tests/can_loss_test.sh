#!/bin/sh
# `finhil bench falsify` with CAN loss in the search space: every evaluation is a bench run with the point's drop
# rate applied by the bench's fault injection; -j is ignored (one bus); falsify.json lists the bench runs, and
# each run's plan.json carries the drop fault with the point's rate.
#   can_loss_test.sh FINHIL
set -u
FINHIL=$1
out=$(mktemp -d /tmp/finhil-falsify-canloss.XXXXXX)
trap 'rm -rf "$out"' EXIT
"$FINHIL" bench falsify bench/falsify/tests/data/falsify_can_loss.yaml --scenario full_state_can_loss \
  --search random --budget 3 --seed 5 -j 2 --objective criteria --domain 169 --can-port 45670 --out "$out" \
  >"$out/stdout" 2>"$out/stderr"
rc=$?
cat "$out/stdout"
grep -q "ignored: the search has CAN loss" "$out/stderr" || { echo "FAIL: -j 2 not reported as ignored"; cat "$out/stderr"; exit 1; }
[ "$rc" = 0 ] || [ "$rc" = 1 ] || { echo "FAIL: exit $rc"; cat "$out/stderr"; exit 1; }
/usr/bin/python3 - "$out" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
j = json.load(open(os.path.join(out, "falsify.json")))
ev = j["evaluations_list"]
assert len(ev) == 3, len(ev)
assert j["controller"]["kind"] == "builtin", j["controller"]
assert j["controller"]["evaluated"].startswith("bench"), j["controller"]
for e in ev:
    d = e["bench_run_dir"]
    assert d and os.path.isdir(d), d
    plans = glob.glob(os.path.join(d, "**", "plan.json"), recursive=True)
    assert len(plans) == 1, plans
    plan = json.load(open(plans[0]))
    rate = e["parameters"]["can_loss"]
    drops = [f for f in plan.get("can_faults", []) if f["kind"] == "drop"]
    assert drops, "no drop fault in %s" % plans[0]
    assert abs(drops[0]["probability"] - rate) < 1e-12, (drops[0], rate)
    assert drops[0]["t_start_s"] > 0, drops[0]   # during the run, not the pre-run handshake
    assert e["robustness"] is not None, e
    assert e["outside_assumptions"] and "no_can_loss" in e["outside_assumptions"], e["outside_assumptions"]
print("ok: 3 bench evaluations with CAN loss", [round(e["robustness"], 4) for e in ev])
PY
