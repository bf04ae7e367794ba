#!/usr/bin/env bash
# tools/bench-nodes.sh — node benchmarks (docs/nodes.md "Performance"); prints one JSON object.
#   tools/bench-nodes.sh [BIN_DIR] [TEST_BIN_DIR] [--lockstep-s 10] [--realtime-s 60] [--fifo PRIO]
#                        [--watchdog-s 0.2]   (the real-time run's plant watchdog: a measurement run on a
#                        shared box must not end at the first 20 ms stall; the safety test uses 20 ms)
# 1. lockstep: paper scenario (robust_full_state, 1 kHz), plant + controller + driver processes, udp CAN
#    on loopback: simulated seconds per wall second (START → both results) and the plant's per-cycle
#    breakdown (sample+encode+send, wait for the amplifier frame = controller round trip, RK4 integration).
# 2. real time, 1 kHz: cycle lateness p50/p99/max and deadline misses of both nodes (NodeStatus), sensor
#    frame → amplifier frame latency p50/p99 from the CAN timestamps of the bench's passive listener
#    (POT with tick k → AMP_CMD echoing tick k), RSS of each node.
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/build/bin}; TBIN=${2:-$ROOT/build/tests}
shift $(( $# >= 2 ? 2 : $# ))
LS=10; RTS=60; FIFO=0; WD=0.2
while [ $# -gt 0 ]; do
  case "$1" in
    --lockstep-s) LS=$2; shift 2 ;;
    --realtime-s) RTS=$2; shift 2 ;;
    --fifo) FIFO=$2; shift 2 ;;
    --watchdog-s) WD=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
cd "$ROOT"
WORK=$(mktemp -d /tmp/finhil-bench-nodes.XXXXXX)
PIDS=()
trap 'for p in "${PIDS[@]:-}"; do kill "$p" 2>/dev/null; done; rm -rf "$WORK"' EXIT
export FINHIL_DDS_DOMAIN=${FINHIL_DDS_DOMAIN:-195}

run_pair() {  # run_pair NAME CAN driver-args...   (CTL_EXTRA: extra controller flags)
  local name=$1 can=$2; shift 2
  "$BIN/finhil-plant" --once --realtime-fifo "$FIFO" >"$WORK/$name-plant.log" 2>&1 & local pp=$!; PIDS+=($pp)
  "$BIN/finhil-controller" --once --realtime-fifo "$FIFO" ${CTL_EXTRA:-} >"$WORK/$name-controller.log" 2>&1 & local cp=$!; PIDS+=($cp)
  "$TBIN/finhil_run_driver" --can "$can" --timeout $((RTS + 60)) "$@" >"$WORK/$name.json" 2>"$WORK/$name-driver.log"
  local rc=$?
  wait $pp $cp 2>/dev/null
  return $rc
}

run_pair lockstep "udp://239.74.163.2:43210?iface=127.0.0.1" --duration "$LS" ||
  { echo "{\"error\": \"lockstep run failed\"}"; cat "$WORK"/lockstep*.log >&2; exit 1; }
# As the plant's watchdog: the measurement run must survive the stalls of a shared box, so the controller's
# sensor/status freshness interlocks (50 ms / 100 ms) are widened for it.
CTL_EXTRA="--safety sensor_timeout_s=${WD_SENSORS:-0.5},status_timeout_s=${WD_STATUS:-1}" \
run_pair realtime "udp://239.74.163.2:43211?iface=127.0.0.1" --mode realtime --duration "$RTS" \
  --start-delay 0.5 --watchdog-s "$WD" --candump "$WORK/rt-can.log" ||
  { echo "{\"error\": \"real-time run failed\"}"; cat "$WORK"/realtime*.log >&2; exit 1; }

/usr/bin/python3 - "$WORK" "$LS" "$RTS" "$FIFO" <<'EOF'
import json, sys, re, os
work, ls, rts, fifo = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
L = json.load(open(f"{work}/lockstep.json")); R = json.load(open(f"{work}/realtime.json"))
def grab(path, tag):
    for line in open(path):
        if tag in line:
            return json.loads(line.split(tag + ": ", 1)[1])
    return None
brk = grab(f"{work}/lockstep-plant.log", "lockstep cycle breakdown")
# sensor frame -> amplifier frame latency from the listener's CAN timestamps
pot, lat = {}, []
for line in open(f"{work}/rt-can.log"):
    ts, _, fr = line.split()
    t = float(ts.strip("()")); cid, data = fr.split("#")
    b = bytes.fromhex(data)
    if cid == "181": pot[b[2] | (b[3] << 8)] = t
    elif cid == "101":
        k = b[2] | (b[3] << 8)
        if k in pot: lat.append((t - pot.pop(k)) * 1e6)
lat.sort()
pc = lambda q: round(lat[min(len(lat) - 1, int(q * len(lat)))], 1) if lat else None
node = lambda d, n: {k: d["status"][n][k] for k in ("cycles", "deadline_misses", "lateness_p50_us",
                      "lateness_p99_us", "lateness_max_us", "rss_mib")}
out = {
  "machine": {"cpus": os.cpu_count(), "kernel": os.uname().release, "sched_fifo_priority": fifo},
  "lockstep": {"scenario": "paper, robust_full_state, 1 kHz, udp CAN (loopback), 3 processes",
               "sim_s": ls, "run_wall_s": round(L["run_wall_s"], 4),
               "sim_s_per_wall_s": round(L["speedup"], 2), "per_cycle_us": brk,
               "controller_compute_ns": L["controller_compute_ns"],
               "rss_mib": {n: L["status"][n]["rss_mib"] for n in ("plant", "controller")},
               "outcome": L["outcome"]},
  "realtime": {"period_us": 1000, "duration_s": rts, "outcome": R["outcome"],
               "plant": node(R, "plant"), "controller": node(R, "controller"),
               "sensor_to_amplifier_latency_us": {"p50": pc(0.5), "p99": pc(0.99), "max": pc(1.0),
                                                  "pairs": len(lat)},
               "controller_compute_ns": R["controller_compute_ns"]},
}
print(json.dumps(out, indent=2))
EOF
