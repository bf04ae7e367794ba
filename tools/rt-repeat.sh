#!/usr/bin/env bash
# The paper suite in real time on the emulator, repeated: how many repeats meet every expect, with no
# over-current. Prints one JSON document (the machine's load before and after, per repeat and run: verdict,
# outcome, RMS/peak fin error, deadline misses, E2E errors/timeouts, what real-time setting was refused, and the
# finhil nodes of other benches running SCHED_FIFO at the start of each repeat: they compete for the same cores).
#   tools/rt-repeat.sh [-n REPEATS] [-b BIN_DIR] [-o OUT_DIR] [--domain D] [--can-port P]
#   tools/rt-repeat.sh --write-suite FILE     # only write the real-time copy of scenarios/paper.yaml
# The real-time copy pins time_mode realtime, starts 0.3 s after START and allows 50 deadline misses of 2000
# ticks (a 2-vCPU VM shared with builds); every physics criterion is the emulator's (lockstep) one.
# Defaults: 10 repeats, build/bin, /tmp/finhil-rt-repeat, DDS domain 136, CAN udp port 46103.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
N=10 BIN="$ROOT/build/bin" OUT=/tmp/finhil-rt-repeat DOMAIN=136 PORT=46103 WRITE=""
while [ $# -gt 0 ]; do
  case "$1" in
    -n) N=$2; shift 2 ;;
    -b) BIN=$2; shift 2 ;;
    -o) OUT=$2; shift 2 ;;
    --domain) DOMAIN=$2; shift 2 ;;
    --can-port) PORT=$2; shift 2 ;;
    --write-suite) WRITE=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "rt-repeat: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
write_suite() {  # write_suite DST: scenarios/paper.yaml in real time on the emulator
  $PY - "$ROOT/scenarios/paper.yaml" "$1" <<'PYEOF'
import os, sys, yaml
src, dst = sys.argv[1], sys.argv[2]
s = yaml.safe_load(open(src))
d = s.setdefault("defaults", {})
d["time_mode"] = "realtime"
d["start_delay_s"] = 0.3
d["plant"]["card"] = os.path.normpath(os.path.join(os.path.dirname(src), d["plant"]["card"]))
c = d.setdefault("criteria", {})
c["deadline_misses_max"] = 50
c["e2e_errors_max"] = 0
c["e2e_timeouts_max"] = 0
s["suite"] = "paper_realtime"
yaml.safe_dump(s, open(dst, "w"), sort_keys=False)
PYEOF
}
if [ -n "$WRITE" ]; then write_suite "$WRITE"; exit 0; fi
rm -rf "$OUT"
mkdir -p "$OUT"
write_suite "$OUT/paper_realtime.yaml"
uptime >"$OUT/uptime-before"
for i in $(seq 1 "$N"); do
  # real-time processes of others competing for the 2 cores (none of this script's nodes run between repeats)
  ps -eo cls=,rtprio=,comm= | awk '$1 == "FF" || $1 == "RR"' >"$OUT/rt-others-$i" || true
  "$BIN/finhil" bench run "$OUT/paper_realtime.yaml" -o "$OUT/repeat-$i" --domain "$DOMAIN" --can-port "$PORT" \
    --progress quiet >"$OUT/repeat-$i.log" 2>&1 || true
  uptime >"$OUT/uptime-$i"
done
uptime >"$OUT/uptime-after"
$PY - "$OUT" "$N" <<'PYEOF'
import glob, json, os, sys
out, n = sys.argv[1], int(sys.argv[2])
doc = {"suite": "scenarios/paper.yaml (real time, emulator)", "repeats": n,
       "uptime_before": open(os.path.join(out, "uptime-before")).read().strip(),
       "uptime_after": open(os.path.join(out, "uptime-after")).read().strip(), "runs": []}
passed = overcurrent = 0
for i in range(1, n + 1):
    d = os.path.join(out, "repeat-%d" % i)
    others = [l.split() for l in open(os.path.join(out, "rt-others-%d" % i)) if l.strip()]
    rep = {"repeat": i, "uptime": open(os.path.join(out, "uptime-%d" % i)).read().strip().split("load average: ")[-1],
           "rt_processes_of_others": sorted("%s %s" % (o[2] if len(o) > 2 else "?", o[1]) for o in others
                                            if len(o) > 2 and o[2].startswith("finhil")),
           "runs": []}
    try:
        report = json.load(open(os.path.join(d, "report.json")))
    except (OSError, ValueError) as e:
        rep["error"] = "no report.json: %s" % e
        report = {"runs": []}
    ok = len(report["runs"]) == 4
    for r in sorted(report["runs"], key=lambda r: r["scenario"]):
        m = r["metrics"]
        reason = r.get("outcome_reason") or ""
        oc = "over-current" in reason.lower() or "overcurrent" in reason.lower()
        overcurrent += oc
        refused = set()
        for st in glob.glob(os.path.join(r["run_dir"], "status.json")):
            for node in json.load(open(st)).get("nodes", []):
                if node.get("realtime"): refused.add("%s: %s" % (node.get("node_name"), node["realtime"]))
        rep["runs"].append({"scenario": r["scenario"], "verdict": r["verdict"], "met_expect": r["met_expect"],
                            "outcome": r["outcome"], "reason": reason[:200], "over_current": oc,
                            "rms_fin_error_deg": m.get("rms_fin_error_deg"),
                            "peak_fin_error_deg": m.get("peak_fin_error_deg"),
                            "deadline_misses": m.get("deadline_misses"), "e2e_errors": m.get("e2e_errors"),
                            "e2e_timeouts": m.get("e2e_timeouts"), "realtime_refused": sorted(refused)})
        ok = ok and r["met_expect"] and not oc
    rep["pass"] = ok
    passed += ok
    doc["runs"].append(rep)
doc["passed"] = passed
doc["over_current"] = overcurrent
print(json.dumps(doc, indent=1))
PYEOF
