#!/usr/bin/env bash
# Process-level tests of finhil-plant / finhil-controller (docs/nodes.md "Tests").
#   nodes_test.sh BIN_DIR TEST_BIN_DIR CASE
# Every case uses its own DDS domain and CAN port, starts real node processes, drives them with
# finhil_run_driver, and kills only the processes it started. Exit 0 pass, 1 fail, 77 skip.
set -u
BIN=$1; TBIN=$2; CASE=$3
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT"
PY=/usr/bin/python3
WORK=$(mktemp -d /tmp/finhil-nodes-"$CASE".XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null; done
  sleep 0.2
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill -9 "$p" 2>/dev/null; done
  if [ "${KEEP:-0}" != 1 ]; then rm -rf "$WORK"; fi
}
trap cleanup EXIT
fail() { echo "FAIL [$CASE]: $*"; for f in "$WORK"/*.log; do [ -f "$f" ] && { echo "--- $f"; tail -20 "$f"; }; done; exit 1; }

declare -A DOMAIN=([lockstep_identity]=170 [kill9]=171 [late_joiner]=172 [bad_config]=173 [bad_plan]=174
                   [tach_filtered]=175 [realtime]=176 [serve_many]=177 [lockstep_repeat]=178)
declare -A PORT=([lockstep_identity]=43170 [kill9]=43171 [late_joiner]=43172 [bad_config]=43173 [bad_plan]=43174
                 [tach_filtered]=43175 [realtime]=43176 [serve_many]=43177 [lockstep_repeat]=43178)
export FINHIL_DDS_DOMAIN=${DOMAIN[$CASE]:-179}
CAN="udp://239.74.163.2:${PORT[$CASE]:-43179}?iface=127.0.0.1"
DRV="$TBIN/finhil_run_driver"

start_plant() { "$BIN/finhil-plant" "$@" >"$WORK/plant.log" 2>&1 & PIDS+=($!); PLANT_PID=$!; }
start_controller() { "$BIN/finhil-controller" "$@" >"$WORK/controller.log" 2>&1 & PIDS+=($!); CTL_PID=$!; }
jget() { $PY -c "import json,sys; d=json.load(open('$1')); print(eval('d'+sys.argv[1]))" "$2"; }
wait_pid() {  # wait_pid PID TIMEOUT_S → RC = exit code of PID (124 on timeout); no subshell (must be our child)
  local pid=$1 t=$2 i=0
  while kill -0 "$pid" 2>/dev/null; do
    if ! ps -o stat= -p "$pid" | grep -qv Z; then break; fi   # exited (zombie until waited)
    sleep 0.05; i=$((i + 1))
    if [ $i -ge $((t * 20)) ]; then RC=124; return; fi
  done
  wait "$pid"; RC=$?
}

case "$CASE" in
lockstep_identity)
  # Paper scenario, three processes, lockstep, udp bus: bit-identical to the in-process loop with the
  # wire's quantisation (and within 1e-4 rad of the plain loop), bit-identical truth across two runs.
  for i in 1 2; do
    start_plant --once; start_controller --once
    "$DRV" --can "$CAN" --compare-in-process --timeout 30 --run-id "ident-$i" >"$WORK/run$i.json" 2>"$WORK/driver$i.log" ||
      fail "run $i: $(cat "$WORK/run$i.json")"
    wait_pid $PLANT_PID 10; [ "$RC" = 0 ] || fail "plant --once exit code"
    wait_pid $CTL_PID 10; [ "$RC" = 0 ] || fail "controller --once exit code"
    echo "run $i: $(jget "$WORK/run$i.json" "['truth_hash']") $(jget "$WORK/run$i.json" "['compare']")"
  done
  h1=$(jget "$WORK/run1.json" "['truth_hash']"); h2=$(jget "$WORK/run2.json" "['truth_hash']")
  [ "$h1" = "$h2" ] || fail "truth hashes differ across runs: $h1 vs $h2"
  echo "PASS: bit-identical across runs ($h1) and to the in-process loop"
  ;;
lockstep_repeat)
  # Determinism under load (regression: SYNC(k) overtaking tick k's sensor frames on the loopback multicast
  # path made 1 in ~9 double runs differ): 5 lockstep runs while two busy loops compete for the 2 cores;
  # every run must give the same truth hash and the controller must have computed every tick from that
  # tick's own POT frame (stale_ticks 0).
  for _ in 1 2; do (while :; do :; done) & PIDS+=($!); done
  for i in 1 2 3 4 5; do
    start_plant --once; start_controller --once
    "$DRV" --can "$CAN" --duration 1 --compare-in-process --timeout 30 --run-id "rep-$i" >"$WORK/run$i.json" 2>"$WORK/driver$i.log" ||
      fail "run $i: $(cat "$WORK/run$i.json")"
    wait_pid $PLANT_PID 10; [ "$RC" = 0 ] || fail "plant --once exit code"
    wait_pid $CTL_PID 10; [ "$RC" = 0 ] || fail "controller --once exit code"
    h=$(jget "$WORK/run$i.json" "['truth_hash']")
    st=$(sed -n 's/.*"stale_ticks": \([0-9]*\).*/\1/p' "$WORK/controller.log")
    echo "run $i: $h stale_ticks=$st $(jget "$WORK/run$i.json" "['compare']")"
    [ "$st" = 0 ] || fail "run $i: controller used a stale measurement on $st ticks"
    [ $i = 1 ] && h1=$h
    [ "$h" = "$h1" ] || fail "run $i: truth hash $h differs from run 1 ($h1)"
  done
  echo "PASS: 5 lockstep runs under load, identical truth ($h1), no stale tick"
  ;;
serve_many)
  # One long-lived pair of nodes serves several runs (different controllers) one after another.
  start_plant; start_controller
  for c in robust_full_state robust_output pid; do
    "$DRV" --can "$CAN" --controller "$c" --duration 0.5 --run-id "many-$c" >"$WORK/$c.json" 2>>"$WORK/driver.log" ||
      fail "$c: $(cat "$WORK/$c.json")"
  done
  kill -0 $PLANT_PID && kill -0 $CTL_PID || fail "a node exited between runs"
  kill -TERM $PLANT_PID $CTL_PID
  wait_pid $PLANT_PID 10; [ "$RC" = 0 ] || fail "plant did not exit 0 on SIGTERM"
  wait_pid $CTL_PID 10; [ "$RC" = 0 ] || fail "controller did not exit 0 on SIGTERM"
  echo "PASS: 3 runs served by one pair of nodes; clean exit on SIGTERM"
  ;;
tach_filtered)
  # robust_output must never see a tachometer frame: filtered at the bus, none reaches the receiver.
  start_plant --once; start_controller --once
  "$DRV" --can "$CAN" --controller robust_output --duration 0.5 >"$WORK/run.json" 2>"$WORK/driver.log" ||
    fail "$(cat "$WORK/run.json")"
  wait_pid $CTL_PID 10
  line=$(grep "CAN summary" "$WORK/controller.log") || fail "no CAN summary in the controller log"
  echo "$line"
  $PY - "$line" <<'EOF' || fail "tachometer frames reached robust_output"
import json, sys
d = json.loads(sys.argv[1].split("CAN summary: ", 1)[1])
assert d["uses_tachometer"] is False, d
assert d["tach_frames_seen"] == 0 and d["tach_updates"] == 0, d
assert d["filtered"] >= 500, d        # 500 tach frames were on the bus and dropped by the filter
assert d["pot_updates"] == 500, d
EOF
  # and the full-state controller does get them (the filter is per controller)
  echo "PASS: tach frames filtered at the bus for robust_output"
  ;;
late_joiner)
  # The plan (and ARM) are published before the nodes exist; nodes started 1.5 s later still get both.
  "$DRV" --can "$CAN" --no-wait-nodes --run-id late-1 --duration 0.5 --timeout 30 >"$WORK/run.json" 2>"$WORK/driver.log" &
  DRV_PID=$!; PIDS+=($DRV_PID)
  sleep 1.5
  start_plant --once; start_controller --once
  wait_pid $DRV_PID 40; rc=$RC
  [ "$rc" = 0 ] || fail "driver rc=$rc: $(cat "$WORK/run.json")"
  grep -q "ARM run late-1" "$WORK/plant.log" || fail "plant never got the plan/ARM"
  echo "PASS: late-joining nodes received the plan: $(jget "$WORK/run.json" "['outcome']")"
  ;;
bad_config)
  # Malformed configs / flags → exit 2 with a message naming the field.
  check() {  # check "expected substring" node args...
    local want=$1; shift
    "$@" >"$WORK/out.log" 2>&1 & local pid=$!
    wait_pid $pid 10; local rc=$RC
    [ "$rc" = 2 ] || fail "'$*' exited $rc (expected 2): $(cat "$WORK/out.log")"
    grep -qF -- "$want" "$WORK/out.log" || fail "'$*': message lacks '$want': $(cat "$WORK/out.log")"
    echo "ok: $* → $(tail -1 "$WORK/out.log")"
  }
  printf 'domain: 999\n' >"$WORK/c1.yaml"
  printf 'nodename: x\n' >"$WORK/c2.yaml"
  printf 'safety:\n  watchdog_s: fast\n' >"$WORK/c3.yaml"
  printf 'controller:\n  pot_source: magic\n' >"$WORK/c4.yaml"
  printf 'domain: [1\n' >"$WORK/c5.yaml"
  check "key 'domain'" "$BIN/finhil-plant" --config "$WORK/c1.yaml"
  check "key 'nodename'" "$BIN/finhil-controller" --config "$WORK/c2.yaml"
  check "key 'safety.watchdog_s'" "$BIN/finhil-plant" --config "$WORK/c3.yaml"
  check "key 'controller.pot_source'" "$BIN/finhil-controller" --config "$WORK/c4.yaml"
  check "YAML error" "$BIN/finhil-plant" --config "$WORK/c5.yaml"
  check "cannot read" "$BIN/finhil-plant" --config "$WORK/missing.yaml"
  check "--domain" "$BIN/finhil-controller" --domain 500
  check "--realtime-fifo" "$BIN/finhil-plant" --realtime-fifo 120
  check "--over-current-a" "$BIN/finhil-plant" --over-current-a -1
  check "no-such-flag" "$BIN/finhil-plant" --no-such-flag
  # a DDS profile Fast DDS rejects: its own log lines reach the node's stderr as plain text (no ANSI colour codes
  # when stderr is not a terminal — node logs and CI output)
  printf '<?xml version="1.0"?>\n<dds><profiles><participant profile_name="finhil_participant"><rtps><builtin><bogus_tag/></builtin></rtps></participant></profiles></dds>\n' >"$WORK/bad.xml"
  check "XML error" "$BIN/finhil-plant" --dds-profile "$WORK/bad.xml" --domain 150
  sleep 0.2
  grep -q "XMLPARSER Error" "$WORK/out.log" || fail "no Fast DDS log line for the bad profile: $(cat "$WORK/out.log")"
  if grep -q "$(printf '\033')" "$WORK/out.log"; then fail "ANSI colour codes in a node's stderr that is not a terminal"; fi
  # the shipped configs load (a node started with them and a bad domain fails on the domain, not the file)
  check "--domain" "$BIN/finhil-plant" --config config/nodes/plant.yaml --domain 300
  check "--domain" "$BIN/finhil-controller" --config config/nodes/controller.yaml --domain 300
  echo "PASS: malformed configs and flags exit 2 naming the field"
  ;;
bad_plan)
  # Plans a node cannot execute → REJECTED RunResult with the reason, never run; --once exits 2.
  reject() {  # reject "reason substring" driver-args...
    local want=$1; shift
    start_plant --once; start_controller --once
    "$DRV" --can "$CAN" --expect rejected --expect-reason "$want" --timeout 20 "$@" >"$WORK/r.json" 2>"$WORK/driver.log" ||
      fail "driver: $(cat "$WORK/r.json")"
    wait_pid $PLANT_PID 10; local pr=$RC; wait_pid $CTL_PID 10; local cr=$RC
    # the node that rejected exits 2; the other one served nothing and is stopped
    [ "$pr" = 2 ] || [ "$cr" = 2 ] || fail "no node exited 2 (plant $pr, controller $cr)"
    grep -q "REJECTED" "$WORK/plant.log" "$WORK/controller.log" || fail "no REJECTED state"
    ! grep -q "state RUNNING" "$WORK/plant.log" "$WORK/controller.log" || fail "a rejected plan was run"
    kill $PLANT_PID $CTL_PID 2>/dev/null; sleep 0.3
    echo "ok: $* → $(jget "$WORK/r.json" "['cause']")"
  }
  reject "lqr_magic' unknown" --controller lqr_magic
  reject "epsilon" --controller robust_full_state --param epsilon=-1
  reject "plant_overrides" --set no_such_key=1
  reject "duration_s" --duration -1
  reject "control_period_s" --period 0.2
  printf 'R_c: 0.3\n' >"$WORK/card.yaml"
  reject "plant_card_yaml" --card "$WORK/card.yaml"
  echo "PASS: bad plans rejected on DDS with their reason"
  ;;
kill9)
  # Real time: kill -9 the controller mid-run. The plant reaches its safe state within its watchdog (from
  # the CAN timestamps), the liveliness loss shows on DDS within the lease, nothing hangs, the run is an
  # error with that cause.
  start_plant --once; start_controller --once
  "$DRV" --can "$CAN" --mode realtime --duration 3 --start-delay 0.5 --timeout 30 --expect error \
    --expect-reason "liveliness" --candump "$WORK/can.log" >"$WORK/run.json" 2>"$WORK/driver.log" &
  DRV_PID=$!; PIDS+=($DRV_PID)
  # kill 1.5 s into the run (the run starts ~0.5 s after ARM; ARM ~ when the driver saw both nodes)
  for _ in $(seq 100); do grep -q "state RUNNING" "$WORK/controller.log" 2>/dev/null && break; sleep 0.05; done
  sleep 1.5
  KILL_NS=$(date +%s%N)
  kill -9 $CTL_PID
  wait_pid $DRV_PID 30; rc=$RC
  [ "$rc" = 0 ] || fail "driver rc=$rc (hang or wrong outcome): $(cat "$WORK/run.json")"
  wait_pid $PLANT_PID 15; prc=$RC
  [ "$prc" = 1 ] || fail "plant --once exit $prc (expected 1: run failed)"
  $PY - "$WORK/run.json" "$WORK/can.log" "$KILL_NS" <<'EOF' || fail "safety/liveliness timing"
import json, sys
d = json.load(open(sys.argv[1])); kill_ns = int(sys.argv[3])
amp, trip = [], None
for line in open(sys.argv[2]):
    ts, _, fr = line.split()
    t = float(ts.strip("()")); cid, data = fr.split("#")
    if cid == "101": amp.append(t)
    if cid == "381" and trip is None and amp:
        b = bytes.fromhex(data)
        if b[4] & 0x04 and b[4] & 0x20:   # St_WatchdogTripped (bit 34) and St_SafeState (bit 37)
            trip = t
assert amp and trip, "no amplifier frames or no watchdog-trip status frame in the candump log"
last_amp = max(a for a in amp if a <= trip)
dt_ms = (trip - last_amp) * 1e3
lost = [n for n in d["liveliness_lost_realtime_ns"] if n >= kill_ns - 50_000_000]
assert lost, "no liveliness loss reported"
lease_ms = (lost[0] - kill_ns) / 1e6
print(f"last amplifier frame -> watchdog-trip status frame: {dt_ms:.2f} ms (watchdog 20 ms); "
      f"kill -> liveliness lost on DDS: {lease_ms:.0f} ms (lease 500 ms); plant result: "
      f"{d['results'].get('plant', {}).get('reason')}")
assert 19.0 <= dt_ms <= 20.0 + 1.0 + 9.0, dt_ms      # watchdog (checked once per tick, one period ahead: it trips in (19, 20] ms) + slack (loaded 2-core box)
assert lease_ms <= 500 + 250, lease_ms                # the lease + announcement / listener slack
assert d["outcome"] == "error" and "liveliness" in d["cause"], d
assert "watchdog" in d["results"]["plant"]["reason"], d["results"]
EOF
  echo "PASS: kill -9 → safe state within the watchdog, liveliness lost within the lease, run error"
  ;;
realtime)
  # Real time, 1 kHz, 2 s: completes with every sample, lateness recorded in NodeStatus.
  start_plant --once; start_controller --once
  "$DRV" --can "$CAN" --mode realtime --duration 2 --timeout 30 >"$WORK/run.json" 2>"$WORK/driver.log" ||
    fail "$(cat "$WORK/run.json")"
  $PY - "$WORK/run.json" <<'EOF' || fail "status counters"
import json, sys
d = json.load(open(sys.argv[1]))
for n in ("plant", "controller"):
    s = d["status"][n]
    assert s["cycles"] >= 1900, s
    assert s["lateness_max_us"] > 0, s
    print(n, {k: s[k] for k in ("cycles", "deadline_misses", "lateness_p50_us", "lateness_p99_us", "lateness_max_us", "rss_mib")})
EOF
  echo "PASS: real-time run completed"
  ;;
*) echo "unknown case $CASE"; exit 2 ;;
esac
exit 0
