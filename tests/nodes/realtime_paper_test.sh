#!/usr/bin/env bash
# The paper suite (scenarios/paper.yaml) in real time on the emulator: every run must meet its expect, with no
# E2E error or timeout and no ERROR (over-current, watchdog). Real-time criterion for this machine: deadline
# misses <= 50 of 2000 ticks per run (a 2-vCPU VM shared with builds: single wake-ups are delayed by the
# host); every physics criterion is the lockstep suite's. The nodes request SCHED_FIFO 80 + mlockall by
# default; what was refused is printed from status.json. DDS domain 116, CAN udp port 45861.
# At most two attempts (see the end). Usage: realtime_paper_test.sh FINHIL_BINARY OUT_DIR
set -euo pipefail
FINHIL=$1
OUT=$2
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$OUT"
mkdir -p "$OUT"
"$ROOT/tools/rt-repeat.sh" --write-suite "$OUT/paper_realtime.yaml"  # the real-time copy (criteria above)
# One attempt: the suite into OUT/report-N, then the per-node checks. Returns 0 when everything held.
attempt() {
  local n=$1 rc=0
  "$FINHIL" bench run "$OUT/paper_realtime.yaml" -o "$OUT/report-$n" --domain 116 --can-port 45861 -q || rc=$?
  cat "$OUT/report-$n/summary.md" | head -12 | cut -c1-400 || true
  $PY - "$OUT/report-$n" "$ROOT/tools/rt_latency.py" <<'PYEOF' || rc=1
import glob, json, os, subprocess, sys
out, lat = sys.argv[1], sys.argv[2]
bad = []
runs = sorted(glob.glob(os.path.join(out, "paper_realtime", "*", "*", "status.json")))
if len(runs) != 4:
    bad.append(f"expected 4 runs with status.json, found {len(runs)}")
for st in runs:
    d = os.path.dirname(st)
    s = json.load(open(st))
    for n in s["nodes"]:
        print(os.path.basename(d), n["node_name"], "cycles", n["cycles"], "misses", n["deadline_misses"],
              "e2e_errors", n["e2e_errors"], "e2e_timeouts", n.get("e2e_timeouts"),
              "realtime refused:", n.get("realtime") or "nothing")
        if n["e2e_errors"] != 0 or n.get("e2e_timeouts") != 0:
            bad.append(f"{d}: {n['node_name']} E2E errors {n['e2e_errors']} / timeouts {n.get('e2e_timeouts')}")
    print("  sensor->amplifier:", subprocess.run([sys.executable, lat, os.path.join(d, "can.log")],
                                                 capture_output=True, text=True).stdout.strip())
for b in bad:
    print("FAIL:", b)
sys.exit(1 if bad else 0)
PYEOF
  [ "$rc" -eq 0 ] || echo "attempt $n: FAIL (finhil bench run or the checks above)"
  return "$rc"
}
# A host stall of the shared VM (1.5-20 ms, seen by cyclictest too) can break one run's timing criteria; a
# second attempt tells such a stall from a real regression, which fails both.
if attempt 1; then echo "PASS: the paper suite in real time met every expect"; exit 0; fi
echo "attempt 1 failed; one more attempt (a single host stall must not fail the test, a regression fails both)"
if attempt 2; then echo "PASS on attempt 2: the paper suite in real time met every expect"; exit 0; fi
echo "FAIL: the paper suite in real time missed its expects in both attempts"
exit 1
