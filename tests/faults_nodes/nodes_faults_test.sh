#!/usr/bin/env bash
# Node faults seen from the bus (docs/nodes.md "Faults of the nodes", docs/reliability.md "Node faults"):
#   rt_controller_kill9   real time, kill -9 of the controller during a `finhil bench run`: the plant's own AMP_CMD
#                         watchdog reaches Fault within 20 ms + one period of the last AMP_CMD and says so
#                         (ACT_STATUS Fault, heartbeat) whatever the bench does; its last status is never Enabled.
#   bench_kill9           real time, kill -9 of the bench: the nodes it spawned get SIGTERM (PR_SET_PDEATHSIG),
#                         ramp down, disable the amplifier and exit within 1 s, no orphan.
#   attach_bench_kill9    real time, nodes started outside the bench (bench run --attach), kill -9 of the bench:
#                         the nodes see its RunControl writer lose its liveliness, disable within 1 s, keep serving.
#   lockstep_controller_kill9  lockstep, kill -9 of the controller: the plant detects the dead peer in <= 100 ms
#                         (no AMP_CMD / HB_CONTROLLER) and reaches Fault, not after the 1 s lockstep timeout.
# An independent listener (`finhil can log`) records the bus; figures come from its timestamps.
# Usage: nodes_faults_test.sh BIN_DIR CASE REPS OUT_DIR   (prints one JSON line per repetition and a summary)
# DDS domains 138..141 and CAN UDP ports 46200..46299 only.
set -uo pipefail
BIN=$1 CASE=$2 REPS=$3 OUT=$4
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
HERE=$ROOT/tests/faults_nodes
declare -A DOMAIN=([rt_controller_kill9]=138 [bench_kill9]=139 [attach_bench_kill9]=140 [lockstep_controller_kill9]=141)
declare -A PORT=([rt_controller_kill9]=46201 [bench_kill9]=46202 [attach_bench_kill9]=46203 [lockstep_controller_kill9]=46204)
D=${DOMAIN[$CASE]:?unknown case $CASE}
P=${PORT[$CASE]}
URI="udp://239.74.163.2:$P?iface=127.0.0.1"
rm -rf "$OUT"; mkdir -p "$OUT"
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }

mode=realtime; dur=4
[ "$CASE" = lockstep_controller_kill9 ] && { mode=lockstep; dur=60; }
cat >"$OUT/suite.yaml" <<EOF
suite: faults_nodes
defaults:
  plant: {card: $ROOT/config/plant/reference_fin.yaml}
  duration_s: $dur
  time_mode: $mode
  start_delay_s: 0.3
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
scenarios:
  - name: kill
    controller: {name: robust_full_state}
EOF

alive() { [ -d "/proc/$1" ] && ! grep -q '^State:.*Z' "/proc/$1/status" 2>/dev/null; }
node_pid() {  # node_pid OUT exe-suffix: the pid the bench recorded for its node
  $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print(next(n['pid'] for n in d['nodes'] if n['exe'].endswith(sys.argv[2])))" \
    "$1/.finhil-bench.nodes" "$2" 2>/dev/null
}
wait_amp() {  # wait_amp LOG BENCH_PID: until the listener log holds AMP_CMD frames with Amp_Enable = 1 (byte 1
  # bit 4: the run is under way, not the pre-run frames), <= 25 s
  for _ in $(seq 500); do
    grep -q ' 101#..[13579BDF]' "$1" 2>/dev/null && return 0
    alive "$2" || return 1
    sleep 0.05
  done
  return 1
}
# A run that never started (the bench's "nodes not ready" startup race) is no fault-handling result: exit code 3,
# the repetition is repeated (at most twice).
not_started() { echo "rep $1: the run never started: $(grep -h -o 'nodes not ready[^"]*' -r "$2" 2>/dev/null | head -1)"; return 3; }
wait_gone() { for _ in $(seq $(($2 * 20))); do alive "$1" || return 0; sleep 0.05; done; return 1; }

one_rep() {  # one_rep N → prints the rep's JSON on stdout, returns non-zero on a failed expectation
  local n=$1 W="$OUT/rep$n" kill_ns rc=0
  mkdir -p "$W"
  # A process killed with -9 leaves Fast DDS shared-memory ports whose locks make later participants of the
  # domain miss each other (seen: attached nodes never discovered); remove the unused ones first.
  fastdds shm clean >/dev/null 2>&1 || true
  "$BIN/finhil" can log "$URI" "$W/listener.log" --duration 90 --quiet & local LPID=$!; PIDS+=($LPID)
  sleep 0.3
  case "$CASE" in
  rt_controller_kill9|lockstep_controller_kill9)
    "$BIN/finhil" bench run "$OUT/suite.yaml" -o "$W/out" --domain "$D" --can-port "$P" -q >"$W/bench.log" 2>&1 &
    local BPID=$!; PIDS+=($BPID)
    wait_amp "$W/listener.log" "$BPID" || { wait "$BPID"; not_started "$n" "$W/out"; return; }
    sleep 0.7
    local CPID; CPID=$(node_pid "$W/out" finhil-controller)
    kill_ns=$(date +%s%N); kill -9 "$CPID"
    wait "$BPID"; local brc=$?
    sleep 0.3; kill "$LPID" 2>/dev/null; wait "$LPID" 2>/dev/null
    $PY "$HERE/safe_state.py" "$W/listener.log" --after-realtime-ns "$kill_ns" >"$W/state.json"
    local runjson; runjson=$(find "$W/out" -name run.json | head -1)
    $PY - "$W/state.json" "$runjson" "$brc" "$CASE" "$n" <<'EOF' || rc=1
import json, sys
s = json.load(open(sys.argv[1])); run = json.load(open(sys.argv[2])); brc = int(sys.argv[3]); case = sys.argv[4]
plant = next((r for r in run.get("results", run.get("node_results", [])) if isinstance(r, dict) and r.get("node_name") == "plant"), None)
out = {"case": case, "rep": int(sys.argv[5]), "amp_to_fault_ms": s["amp_to_fault_ms"], "kill_to_fault_ms": s["fault_ms"],
       "last_status_state": s["last_status_state"], "status_after_fault": s["status_after_fault"],
       "hb_after_fault": s["hb_after_fault"], "last_hb_state": s["last_hb_state"], "bench_exit": brc,
       "outcome": run.get("outcome")}
print(json.dumps(out))
bound = 20.0 + 1.0 + 9.0 if case == "rt_controller_kill9" else 100.0   # watchdog + one period + host slack | peer loss
bad = []
if s["amp_to_fault_ms"] is None: bad.append("no ACT_STATUS Fault after the last AMP_CMD")
elif s["amp_to_fault_ms"] > bound: bad.append(f"Fault {s['amp_to_fault_ms']} ms after the last AMP_CMD (bound {bound})")
# The watchdog is checked once per tick, one period ahead: it trips in (watchdog - 1 period, watchdog].
if case == "rt_controller_kill9" and s["amp_to_fault_ms"] is not None and s["amp_to_fault_ms"] < 19.0:
    bad.append("Fault before the watchdog time: not the watchdog")
if s["last_status_state"] != "Fault": bad.append(f"last ACT_STATUS says {s['last_status_state']}, not Fault")
if s["hb_after_fault"] < 1: bad.append("no heartbeat after the fault")
if s["last_hb_state"] != "Stopped": bad.append(f"last heartbeat {s['last_hb_state']}, not Stopped")
if run.get("outcome") != "error": bad.append(f"run outcome {run.get('outcome')}, not error")
if brc == 0: bad.append("bench exit 0 for a run with a dead controller")
for b in bad: print("FAIL:", b)
sys.exit(1 if bad else 0)
EOF
    ;;
  bench_kill9|attach_bench_kill9)
    local PPID_ CPID BPID
    if [ "$CASE" = attach_bench_kill9 ]; then
      local part="fn-attach-$$"
      "$BIN/finhil-plant" --domain "$D" --partition "$part" --no-realtime-defaults >"$W/plant.log" 2>&1 & PPID_=$!; PIDS+=($PPID_)
      "$BIN/finhil-controller" --domain "$D" --partition "$part" --no-realtime-defaults >"$W/controller.log" 2>&1 & CPID=$!; PIDS+=($CPID)
      "$BIN/finhil" bench run "$OUT/suite.yaml" -o "$W/out" --domain "$D" --can-port "$P" --attach --partition "$part" -q \
        >"$W/bench.log" 2>&1 & BPID=$!; PIDS+=($BPID)
      wait_amp "$W/listener.log" "$BPID" || { wait "$BPID"; kill "$PPID_" "$CPID"; wait "$PPID_" "$CPID"; not_started "$n" "$W/out"; return; }
    else
      "$BIN/finhil" bench run "$OUT/suite.yaml" -o "$W/out" --domain "$D" --can-port "$P" -q >"$W/bench.log" 2>&1 &
      BPID=$!; PIDS+=($BPID)
      wait_amp "$W/listener.log" "$BPID" || { wait "$BPID"; not_started "$n" "$W/out"; return; }
      PPID_=$(node_pid "$W/out" finhil-plant); CPID=$(node_pid "$W/out" finhil-controller)
    fi
    sleep 0.7
    kill_ns=$(date +%s%N); kill -9 "$BPID"
    local gone=ok
    if [ "$CASE" = bench_kill9 ]; then
      wait_gone "$PPID_" 5 || gone="plant still running 5 s after the bench died"
      wait_gone "$CPID" 5 || gone="$gone; controller still running 5 s after the bench died"
    else
      sleep 2  # the detection comes at the bench participant's 0.6 s lease
      alive "$PPID_" && alive "$CPID" || gone="an attached node exited (it must keep serving)"
      grep -q "bench lost" "$W/controller.log" || gone="$gone; controller log does not name the bench loss"
      grep -q "bench lost" "$W/plant.log" || gone="$gone; plant log does not name the bench loss"
    fi
    sleep 0.3; kill "$LPID" 2>/dev/null; wait "$LPID" 2>/dev/null
    $PY "$HERE/safe_state.py" "$W/listener.log" --after-realtime-ns "$kill_ns" >"$W/state.json"
    $PY - "$W/state.json" "$CASE" "$n" "$gone" <<'EOF' || rc=1
import json, sys
s = json.load(open(sys.argv[1])); case = sys.argv[2]; gone = sys.argv[4]
out = {"case": case, "rep": int(sys.argv[3]), "kill_to_disable_ms": s["first_disable_ms"], "kill_to_off_ms": s["off_ms"],
       "kill_to_last_plant_frame_ms": s["last_plant_frame_ms"], "last_status_state": s["last_status_state"],
       "last_hb_state": s["last_hb_state"], "nodes": gone}
print(json.dumps(out))
bad = []
# spawned nodes: the parent-death signal; attached nodes: the DDS detection, which Fast DDS 2.9 delivers only
# when the bench participant's lease runs out (the bench's slot participant: 0.6 s, docs/dds-qos.md); 1 s both
bound = 1000
if s["first_disable_ms"] is None or s["first_disable_ms"] > bound: bad.append(f"no Amp_Enable = 0 within {bound} ms of the kill ({s['first_disable_ms']})")
if s["off_ms"] is None or s["off_ms"] > bound: bad.append(f"the plant did not report its output off within {bound} ms ({s['off_ms']})")
if s["last_status_state"] == "Enabled": bad.append("the plant's last ACT_STATUS says Enabled")
if s["last_hb_state"] != "Stopped": bad.append(f"last plant heartbeat {s['last_hb_state']}, not Stopped")
if gone != "ok": bad.append(gone)
for b in bad: print("FAIL:", b)
sys.exit(1 if bad else 0)
EOF
    if [ "$CASE" = attach_bench_kill9 ]; then kill "$PPID_" "$CPID" 2>/dev/null; wait "$PPID_" "$CPID" 2>/dev/null; fi
    ;;
  esac
  return $rc
}

fails=0
for n in $(seq "$REPS"); do
  one_rep "$n" >"$OUT/rep$n.out"; rc=$?
  cat "$OUT/rep$n.out"
  for again in 1 2; do
    [ "$rc" = 3 ] || break
    echo "rep $n: repeated ($again)"; mv "$OUT/rep$n" "$OUT/rep$n-not-started-$again"
    one_rep "$n" >"$OUT/rep$n.out"; rc=$?
    cat "$OUT/rep$n.out"
  done
  [ "$rc" = 0 ] || fails=$((fails + 1))
done
# min / median / max of each figure over the repetitions
cat "$OUT"/rep*.out | grep '^{' | $PY -c '
import json, statistics, sys
rows = [json.loads(l) for l in sys.stdin]
keys = [k for k in rows[0] if k.endswith("_ms")] if rows else []
summary = {"case": rows[0]["case"] if rows else None, "reps": len(rows)}
for k in keys:
    v = [r[k] for r in rows if isinstance(r.get(k), (int, float))]
    if v: summary[k] = {"min": min(v), "median": statistics.median(v), "max": max(v)}
print(json.dumps(summary))'
[ "$fails" = 0 ] || fail "$fails of $REPS repetitions failed ($CASE)"
echo "PASS: $CASE, $REPS repetitions"
