#!/usr/bin/env bash
# run.mcap overhead: real-time p99 lateness (status.json, max over the nodes) of the same suite with
# and without run.mcap, rounds alternating (so load drift on a shared machine hits both alike), plus run.mcap's
# size and write time per run (run.json "mcap"). Prints one JSON object.
#   overhead.sh FINHIL [ROUNDS=2] [WORKDIR=/tmp/finhil-mcap-overhead]
set -euo pipefail
finhil="$1"; rounds="${2:-2}"; work="${3:-/tmp/finhil-mcap-overhead}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
rm -rf "$work"; mkdir -p "$work"
for r in $(seq 1 "$rounds"); do
  for mode in mcap no_mcap; do
    extra=(); [ "$mode" = no_mcap ] && extra=(--no-mcap)
    "$finhil" bench run "$here/suite_realtime.yaml" --domain 202 --can-port 45730 --bin-dir "$(dirname "$finhil")" \
      --progress quiet --out "$work/$mode-$r" "${extra[@]}" > "$work/$mode-$r.log" 2>&1 || true
  done
done
/usr/bin/python3 - "$work" <<'PY'
import glob, json, os, statistics, sys
work = sys.argv[1]
out = {}
for mode in ("mcap", "no_mcap"):
    p99, p50, cost = [], [], []
    for run in sorted(glob.glob(f"{work}/{mode}-*/*/*/*/run.json")):
        d = os.path.dirname(run)
        rj = json.load(open(run))
        if rj["outcome"] != "completed":
            continue
        nodes = json.load(open(os.path.join(d, "status.json")))["nodes"]
        p99.append(max(n["lateness_p99_us"] for n in nodes if n.get("lateness_p99_us") is not None))
        p50.append(max(n["lateness_p50_us"] for n in nodes if n.get("lateness_p50_us") is not None))
        if "mcap" in rj:
            cost.append(rj["mcap"])
    out[mode] = {"runs": len(p99), "lateness_p99_us": p99, "lateness_p99_us_median": statistics.median(p99) if p99 else None,
                 "lateness_p50_us_median": statistics.median(p50) if p50 else None}
    if cost:
        out[mode]["mcap_bytes_mean"] = statistics.mean(c["bytes"] for c in cost)
        out[mode]["mcap_messages_mean"] = statistics.mean(c["messages"] for c in cost)
        out[mode]["mcap_write_ms"] = [round(c["write_ms"], 1) for c in cost]
        out[mode]["mcap_write_ms_median"] = statistics.median(c["write_ms"] for c in cost)
        if all("cpu_ms" in c for c in cost):
            out[mode]["mcap_cpu_ms_median"] = statistics.median(c["cpu_ms"] for c in cost)
a, b = out["mcap"]["lateness_p99_us_median"], out["no_mcap"]["lateness_p99_us_median"]
if a is not None and b:
    out["p99_change_percent"] = round(100.0 * (a - b) / b, 1)
print(json.dumps(out, indent=1))
PY
