#!/usr/bin/env bash
# tools/rt-compare.sh — the nodes' timing against this machine's floor, in one go; prints one JSON object.
#   tools/rt-compare.sh [BUILD_DIR] [--seconds 10] [--out DIR]
# 1. cyclictest (rt-tests) at 1 kHz, SCHED_FIFO 80, mlockall: wake-up latency p99 and wake-ups > T/2.
# 2. finhil_udp_rtt: the raw UDP multicast round trip on 127.0.0.1 between two processes (IP_MULTICAST_IF
#    127.0.0.1, TTL 1), the floor under a lockstep tick.
# 3. the nodes in real time: robust_full_state of the paper suite, --seconds long, through `finhil bench run`
#    (the nodes request SCHED_FIFO 80 + mlockall): plant and controller lateness p99 and deadline misses from
#    status.json, sensor -> amplifier latency (POT(k) -> AMP_CMD(k), bus timestamps) from can.log.
# 4. the nodes in lockstep: the same scenario; cost per tick = the plant's cycle breakdown (send + wait for the
#    answer + RK4) from its log.
# Ratios: node lateness p99 / cyclictest p99 (aim <= 1.5), deadline misses vs cyclictest's wake-ups > T/2,
# lockstep cost per tick / raw round trip p50 (aim <= 1.5).
# DDS domain 117, CAN udp port 45862, round-trip ports 45863/45864 (loopback only).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$ROOT/build
SECONDS_RUN=10
OUT=""
if [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; then BUILD=$(cd "$1" && pwd); shift; fi
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) SECONDS_RUN=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    *) echo "rt-compare: unknown option $1" >&2; exit 2 ;;
  esac
done
PY=/usr/bin/python3
WORK=${OUT:-$(mktemp -d /tmp/finhil-rt-compare.XXXXXX)}
mkdir -p "$WORK"
command -v cyclictest >/dev/null || { echo "rt-compare: cyclictest missing (apt-get install rt-tests; tools/setup.sh)" >&2; exit 2; }
LOOPS=$((SECONDS_RUN * 1000))

# 1. cyclictest: one thread, 1000 us interval, FIFO 80, histogram up to 20 ms (1 us buckets), no output per loop.
cyclictest -q -m -t1 -p80 -i1000 -l"$LOOPS" -h20000 >"$WORK/cyclictest.txt" 2>"$WORK/cyclictest.err" ||
  { echo "rt-compare: cyclictest failed: $(cat "$WORK/cyclictest.err")" >&2; exit 1; }

# 2. raw round trip.
"$BUILD/bin/finhil_udp_rtt" --count 20000 --warmup 1000 >"$WORK/udp_rtt.json"

# 3./4. the nodes: the paper suite's robust_full_state, real time and lockstep.
$PY - "$ROOT/scenarios/paper.yaml" "$WORK" "$SECONDS_RUN" <<'PYEOF'
import copy, os, sys, yaml
src, work, secs = sys.argv[1], sys.argv[2], float(sys.argv[3])
s = yaml.safe_load(open(src))
d = s["defaults"]
d["plant"]["card"] = os.path.normpath(os.path.join(os.path.dirname(src), d["plant"]["card"]))
d["duration_s"] = secs
d["criteria"] = {}
s["scenarios"] = [dict(name="full_state", controller={"name": "robust_full_state"}, expect="pass")]
for mode in ("realtime", "lockstep"):
    m = copy.deepcopy(s)
    m["suite"] = "rt_compare_" + mode
    m["defaults"]["time_mode"] = mode
    if mode == "realtime":
        m["defaults"]["start_delay_s"] = 0.3
    yaml.safe_dump(m, open(os.path.join(work, mode + ".yaml"), "w"), sort_keys=False)
PYEOF
for mode in realtime lockstep; do
  "$BUILD/bin/finhil" bench run "$WORK/$mode.yaml" -o "$WORK/$mode" --domain 117 --can-port 45862 -q \
    --format json >"$WORK/$mode.out" 2>&1 || true
done

$PY - "$WORK" "$ROOT/tools/rt_latency.py" <<'PYEOF'
import glob, json, os, re, subprocess, sys
work, lat = sys.argv[1], sys.argv[2]

def cyclictest(path):
    hist, p99, over = {}, None, 0
    for line in open(path):
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            hist[int(m.group(1))] = int(m.group(2))
        m = re.match(r"^# Histogram Overflows:\s+(\d+)", line)
        if m:
            over = int(m.group(1))
    n = sum(hist.values()) + over
    acc, target = 0, 0.99 * n
    for us in sorted(hist):
        acc += hist[us]
        if acc >= target:
            p99 = us
            break
    late = sum(c for us, c in hist.items() if us > 500) + over
    mx = max((us for us, c in hist.items() if c), default=None)
    return {"samples": n, "p99_us": p99, "max_us": mx if not over else ">20000", "wakeups_over_half_period": late}

def run_dir(mode):
    d = glob.glob(os.path.join(work, mode, "*", "*", "*", "status.json"))
    return os.path.dirname(d[0]) if d else None

res = {"cyclictest": cyclictest(os.path.join(work, "cyclictest.txt")),
       "udp_rtt": json.load(open(os.path.join(work, "udp_rtt.json")))}
rt = run_dir("rt_compare_realtime") or run_dir("realtime")
if rt:
    st = json.load(open(os.path.join(rt, "status.json")))
    nodes = {n["node_name"]: {k: n.get(k) for k in ("cycles", "deadline_misses", "lateness_p50_us", "lateness_p99_us",
                                                     "lateness_max_us", "e2e_errors", "e2e_timeouts", "realtime")}
             for n in st["nodes"]}
    out = subprocess.run([sys.executable, lat, os.path.join(rt, "can.log")], capture_output=True, text=True).stdout
    res["realtime"] = {"nodes": nodes, "sensor_to_amplifier": json.loads(out) if out.strip() else None,
                       "run_dir": rt}
ls = run_dir("rt_compare_lockstep") or run_dir("lockstep")
if ls:
    txt = open(os.path.join(ls, "logs", "plant.log")).read()
    m = re.search(r"lockstep cycle breakdown: (\{[^}]*\})", txt)
    if m:
        b = json.loads(m.group(1))
        b["cost_per_tick_us"] = round(b["sample_encode_send_us"] + b["wait_amplifier_us"] + b["integrate_rk4_us"], 2)
        res["lockstep"] = b
ct, ratios = res["cyclictest"], {}
if "realtime" in res and ct["p99_us"]:
    for name, n in res["realtime"]["nodes"].items():
        ratios[name + "_lateness_p99_over_cyclictest_p99"] = round(n["lateness_p99_us"] / ct["p99_us"], 2)
        ratios[name + "_deadline_misses_minus_cyclictest_late_wakeups"] = n["deadline_misses"] - ct["wakeups_over_half_period"]
if "lockstep" in res:
    ratios["lockstep_cost_per_tick_over_raw_rtt_p50"] = round(res["lockstep"]["cost_per_tick_us"] / res["udp_rtt"]["p50_us"], 2)
res["ratios"] = ratios
res["aims"] = {"lateness_ratio_max": 1.5, "deadline_misses_vs_cyclictest": "<= 0", "lockstep_ratio_max": 1.5}
res["load_average"] = open("/proc/loadavg").read().split()[:3]
print(json.dumps(res, indent=1))
PYEOF
