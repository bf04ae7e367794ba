#!/usr/bin/env bash
# The cost of run.mcap on real-time timing: the paper suite in real time on the emulator, REPEATS times with
# MCAP records and REPEATS times without (--no-mcap), alternating; prints JSON with the nodes' lateness p99 per
# run and the ratio of the medians (with / without). Usage: tools/mcap-overhead.sh [FINHIL] [REPEATS] [OUT]
# run.mcap is written when a run's records are finalised, after the nodes' cycles, so the ratio measures what
# the recording costs the run itself (expected within the run-to-run spread).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
FINHIL=${1:-$ROOT/build/bin/finhil}
REPEATS=${2:-3}
OUT=${3:-$(mktemp -d /tmp/finhil-mcap-overhead.XXXXXX)}
PY=/usr/bin/python3
mkdir -p "$OUT"
$PY - "$ROOT/scenarios/paper.yaml" "$OUT/paper_realtime.yaml" <<'PYEOF'
import os, sys, yaml
src, dst = sys.argv[1], sys.argv[2]
s = yaml.safe_load(open(src))
d = s.setdefault("defaults", {})
d["time_mode"] = "realtime"
d["start_delay_s"] = 0.3
d["plant"]["card"] = os.path.normpath(os.path.join(os.path.dirname(src), d["plant"]["card"]))
s["suite"] = "paper_realtime"
yaml.safe_dump(s, open(dst, "w"), sort_keys=False)
PYEOF
for i in $(seq 1 "$REPEATS"); do
  for mode in mcap nomcap; do
    flag=(); [ "$mode" = nomcap ] && flag=(--no-mcap)
    "$FINHIL" bench run "$OUT/paper_realtime.yaml" -o "$OUT/$mode-$i" --domain 118 --can-port 45871 -q \
      "${flag[@]}" >/dev/null 2>&1 || true
  done
done
$PY - "$OUT" "$REPEATS" <<'PYEOF'
import glob, json, os, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
res = {}
for mode in ("mcap", "nomcap"):
    p99 = {"plant": [], "controller": []}
    mcaps = 0
    for i in range(1, n + 1):
        for st in glob.glob(os.path.join(out, f"{mode}-{i}", "*", "*", "*", "status.json")):
            s = json.load(open(st))
            mcaps += os.path.exists(os.path.join(os.path.dirname(st), "run.mcap"))
            for node in s.get("nodes", []):
                p99.setdefault(node["role"], []).append(node.get("lateness_p99_us", 0.0))
    res[mode] = {"runs": len(p99["plant"]), "run_mcap_files": mcaps,
                 "lateness_p99_us": p99,
                 "median_p99_us": {k: statistics.median(v) if v else None for k, v in p99.items()}}
ratio = {k: (res["mcap"]["median_p99_us"][k] / res["nomcap"]["median_p99_us"][k]
             if res["mcap"]["median_p99_us"][k] and res["nomcap"]["median_p99_us"][k] else None)
         for k in ("plant", "controller")}
print(json.dumps({"repeats": n, "with_mcap": res["mcap"], "without_mcap": res["nomcap"],
                  "p99_ratio_with_over_without": ratio, "load_average": os.getloadavg()}, indent=1))
PYEOF
