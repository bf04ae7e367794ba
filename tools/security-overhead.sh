#!/usr/bin/env bash
# tools/security-overhead.sh — the lockstep cost of DDS-Security (docs/dds-qos.md "Security"): the same suite
# run REPS times without and with --security, alternating (off, on, off, on, ...) so that load drift on a shared
# machine hits both alike; prints one JSON object.
#   tools/security-overhead.sh [--finhil BIN] [--suite FILE] [--reps N] [--domain D] [--can-port P] [--keep DIR]
# Per mode: the bench's wall time (process start to exit: discovery, the PKI-DH handshakes, every run and the
# records) and the sum of the runs' wall_s (report.json: ARM to the last result, the per-run cost); medians
# over the repetitions whose runs all PASSed (a repetition that failed is listed, not counted), and ratio =
# on / off. Exit 0 when every run passed in both modes, else 1.
#   tools/security-overhead.sh --summarize DIR    only the JSON again, from a --keep DIR of an earlier call
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
FINHIL=$ROOT/build/bin/finhil
SUITE=$ROOT/scenarios/paper.yaml
REPS=5
DOMAIN=148
PORT=46420
KEEP=""
SUMMARIZE=""
while [ $# -gt 0 ]; do
  case $1 in
    --finhil) FINHIL=$2; shift 2 ;;
    --suite) SUITE=$2; shift 2 ;;
    --reps) REPS=$2; shift 2 ;;
    --domain) DOMAIN=$2; shift 2 ;;
    --can-port) PORT=$2; shift 2 ;;
    --keep) KEEP=$2; shift 2 ;;
    --summarize) SUMMARIZE=$2; shift 2 ;;
    *) echo "security-overhead.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
case $REPS in ''|*[!0-9]*|0) echo "security-overhead.sh: --reps '$REPS': a positive integer" >&2; exit 2 ;; esac
if [ -n "$SUMMARIZE" ]; then
  WORK=$SUMMARIZE
else
WORK=${KEEP:-$(mktemp -d /tmp/finhil-secbench.XXXXXX)}
mkdir -p "$WORK"
[ -n "$KEEP" ] || trap 'rm -rf "$WORK"' EXIT
rm -f "$WORK/times.txt"
"$FINHIL" security init "$WORK/sec" --force >/dev/null
for i in $(seq 1 "$REPS"); do
  for mode in off on; do
    args=()
    [ "$mode" = on ] && args=(--security "$WORK/sec")
    out=$WORK/$mode-$i
    rm -rf "$out"
    t0=$(date +%s.%N)
    rc=0
    "$FINHIL" bench run "$SUITE" -o "$out" --domain "$DOMAIN" --can-port "$PORT" -q "${args[@]}" >"$out.log" 2>&1 || rc=$?
    t1=$(date +%s.%N)
    echo "$mode $i $rc $t0 $t1 $out" >>"$WORK/times.txt"
  done
done
fi
/usr/bin/python3 - "$WORK/times.txt" "$SUITE" <<'PYEOF'
import json, statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
res = {}
def med(v):
    return round(statistics.median(v), 3) if v else None
for mode in ("off", "on"):
    wall, runs, passed, n_runs = [], [], [], 0
    for m, i, rc, t0, t1, out in rows:
        if m != mode:
            continue
        w, rw, ok = float(t1) - float(t0), None, False
        try:
            rep = json.load(open(out + "/report.json"))
            rw = sum(r["wall_s"] for r in rep["runs"])
            n_runs = len(rep["runs"])
            ok = rc == "0" and all(r["verdict"] == "PASS" for r in rep["runs"])
        except (OSError, ValueError, KeyError):
            pass
        wall.append(round(w, 3))
        runs.append(None if rw is None else round(rw, 3))
        passed.append(ok)
    good = [k for k, ok in enumerate(passed) if ok]
    res[mode] = {"reps": len(wall), "reps_all_pass": len(good), "runs_per_rep": n_runs,
                 "bench_wall_s_median": med([wall[k] for k in good]),
                 "runs_wall_s_median": med([runs[k] for k in good]),
                 "bench_wall_s_all": wall, "runs_wall_s_all": runs, "rep_passed": passed}
def ratio(k):
    a, b = res["off"][k], res["on"][k]
    return round(b / a, 3) if a and b else None
all_pass = all(res[m]["reps_all_pass"] == res[m]["reps"] for m in res)
print(json.dumps({"suite": sys.argv[2], "time_mode": "suite's (paper: lockstep)", "off": res["off"], "on": res["on"],
                  "medians_over": "repetitions whose runs all PASSed",
                  "ratio_bench_wall": ratio("bench_wall_s_median"), "ratio_runs_wall": ratio("runs_wall_s_median"),
                  "aim": "<= 1.3", "all_pass": all_pass}, indent=1))
sys.exit(0 if all_pass else 1)
PYEOF
