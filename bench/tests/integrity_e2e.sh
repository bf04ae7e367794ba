#!/usr/bin/env bash
# End-to-end tests of run tokens, bus integrity and the outside-recorder path, with real nodes (lockstep unless
# stated), DDS domains 170-179 and CAN UDP ports 46500-46599 only.
#   integrity_e2e.sh CASE FINHIL WORKDIR [ROGUE|CYCLONE_SUB]
# CASE  intrusion     a second bench attaches to the first one's partition (--attach) during its suite: the
#                     victim's runs are undisturbed and its status.json/report names the intruder
#       rogue_amp10   a rogue sender on the run's UDP bus, +10 V AMP_CMD with the right counter: ERROR "bus integrity"
#       rogue_offset  the same with the controller's voltage + 0.3 V on every command
#       rogue_dup     duplicated POT frames
#       clean_lockstep, clean_realtime  the lockstep (real-time) suite 5 times: never a bus-integrity finding
#       e2e_off       a suite dropping e2e_errors_max without can_faults: rejected with file:line:col
#       cyclone_record  the Cyclone DDS subscriber started first, then `bench run --attach`: it records every run
# Exit 0 pass, 1 fail, 77 skip.
set -uo pipefail
case_="$1"; finhil="$2"; work="$3/integrity-$case_"; helper="${4:-}"
bindir="${FINHIL_NODE_BIN_DIR:-$(dirname "$finhil")}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
suites="$here/integrity_suites"
rm -rf "$work"; mkdir -p "$work"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done; }
trap cleanup EXIT
fail() { echo "FAIL[$case_]: $*"; exit 1; }
[ -x "$bindir/finhil-plant" ] && [ -x "$bindir/finhil-controller" ] || { echo "SKIP: nodes not built"; exit 77; }
case "$case_" in
  intrusion) dom=170; port=46500 ;; rogue_amp10) dom=171; port=46510 ;; rogue_offset) dom=172; port=46520 ;;
  rogue_dup) dom=173; port=46530 ;; clean_lockstep) dom=174; port=46540 ;; e2e_off) dom=175; port=46550 ;;
  cyclone_record) dom=176; port=46560 ;; clean_realtime) dom=177; port=46570 ;; *) echo "unknown case $case_"; exit 2 ;;
esac
bench() { "$finhil" bench run --domain "$dom" --bin-dir "$bindir" "$@"; }
# stop_reasons and outcome of every run.json/status.json under an output dir, one line per run
runs_of() {
  /usr/bin/python3 - "$1" <<'PY'
import json, pathlib, sys
for run in sorted(pathlib.Path(sys.argv[1]).rglob("run.json")):
    r = json.loads(run.read_text()); st = run.parent / "status.json"
    s = json.loads(st.read_text()) if st.exists() else {}
    print(json.dumps({"run": r["run_id"], "outcome": r["outcome"], "reason": r.get("reason", ""),
                      "stop_reasons": s.get("stop_reasons", [])}))
PY
}

rogue_case() {  # MODE SUITE
  [ -x "$helper" ] || { echo "SKIP: finhil_can_rogue not built"; exit 77; }
  "$helper" "udp://239.74.163.2:$port?iface=127.0.0.1&node=9" "$1" 60 >"$work/rogue.out" 2>&1 & pids+=($!)
  for _ in $(seq 1 100); do grep -q "ROGUE ready" "$work/rogue.out" && break; sleep 0.05; done
  bench "$suites/$2" --can-port "$port" --out "$work/out" -q >"$work/bench.out" 2>&1; rc=$?
  kill -INT "${pids[0]}" 2>/dev/null
  runs_of "$work/out" | tee "$work/runs.jsonl"
  [ "$rc" -ne 0 ] || fail "bench exit 0 with a rogue sender on the bus"
  grep -q '"outcome": "error", "reason": "bus integrity: ' "$work/runs.jsonl" ||
    fail "no run is an ERROR \"bus integrity\": $(cat "$work/runs.jsonl")"
  grep -q 'first t=[0-9]*\.[0-9]* id=0x' "$work/runs.jsonl" || fail "the first offending frame (time, id, payload) is not named"
  grep -q "\"outcome\": \"error\"" "$work/out/report.json" 2>/dev/null || grep -q "bus integrity" "$work/out/report.json" ||
    fail "report.json does not show the error"
  echo "rogue $1: $(grep -c 'bus integrity' "$work/runs.jsonl") run(s) ERROR bus integrity"
}

case "$case_" in
intrusion)
  bench "$suites/realtime2.yaml" --can-port "$port" --out "$work/victim" --json-lines >"$work/victim.jsonl" 2>"$work/victim.err" &
  vpid=$!; pids+=($vpid)
  part=""
  for _ in $(seq 1 400); do
    part=$(grep -o '"dds_partition":"[^"]*"' "$work/victim.jsonl" 2>/dev/null | head -1 | cut -d'"' -f4)
    [ -n "$part" ] && grep -q '"run_start"' "$work/victim.jsonl" && break; sleep 0.05
  done
  [ -n "$part" ] || fail "the victim announced no partition"
  # The attacker: a stock bench attaching to the victim's partition (its pid read from the announcement).
  bench "$suites/attacker1.yaml" --can-port "$((port + 5))" --attach --partition "$part" --out "$work/attacker" \
    --startup-timeout 10 -q >"$work/attacker.out" 2>&1; arc=$?
  wait "$vpid"; vrc=$?
  runs_of "$work/victim" | tee "$work/victim_runs.jsonl"
  # Undisturbed: every run completed with all its data (exit 1 is allowed: a real-time verdict on a shared host).
  [ "$vrc" -le 1 ] || fail "victim exit $vrc: its runs were disturbed: $(tail -5 "$work/victim.err")"
  [ "$(grep -c '"outcome": "completed"' "$work/victim_runs.jsonl")" -eq 2 ] || fail "victim: not 2 completed runs"
  grep -q 'bench: intrusion: node' "$work/victim_runs.jsonl" || fail "the victim's records do not name the intrusion"
  grep -q "intrusion" "$work/victim/report.json" || fail "the victim's report.json does not show the intrusion"
  host=$(hostname | cut -c1-24)
  grep -q "another bench '$host:[0-9]*:" "$work/victim_runs.jsonl" || fail "the intruder's identity is not named"
  [ "$arc" -ne 0 ] || fail "the attacker's bench ran its plans on the victim's nodes (exit 0)"
  echo "intrusion: victim 2/2 completed, intrusion named: $(grep -o "ignored [0-9]* plan(s)/command(s) of another bench '[^']*'" "$work/victim_runs.jsonl" | head -1); attacker exit $arc"
  ;;
rogue_amp10) rogue_case amp10 lockstep3.yaml ;;
rogue_offset) rogue_case offset realtime2.yaml ;;
rogue_dup) rogue_case duplicate lockstep3.yaml ;;
clean_lockstep|clean_realtime)
  s=lockstep3.yaml; [ "$case_" = clean_realtime ] && s=realtime2.yaml
  total=0
  for i in 1 2 3 4 5; do
    bench "$suites/$s" --can-port "$port" --out "$work/out-$i" -q >"$work/bench-$i.out" 2>&1
    runs_of "$work/out-$i" >"$work/runs-$i.jsonl"
    [ -s "$work/runs-$i.jsonl" ] || fail "round $i: no runs recorded: $(tail -3 "$work/bench-$i.out")"
    if grep -q "bus integrity" "$work/runs-$i.jsonl"; then fail "false alarm, round $i: $(grep 'bus integrity' "$work/runs-$i.jsonl")"; fi
    total=$((total + $(wc -l <"$work/runs-$i.jsonl")))
  done
  echo "$case_: 5 rounds, $total runs, 0 bus-integrity findings"
  ;;
e2e_off)
  "$finhil" scenario check "$suites/e2e_off.yaml" >"$work/check.out" 2>&1; rc=$?
  [ "$rc" -eq 2 ] || fail "scenario check exit $rc, expected 2: $(cat "$work/check.out")"
  grep -Eq 'e2e_off\.yaml:20:[0-9]+: .*e2e_errors_max' "$work/check.out" || fail "no file:line:col at the null: $(cat "$work/check.out")"
  if grep -Eq 'e2e_off\.yaml:2[1-9]:' "$work/check.out"; then fail "the scenario with can_faults was rejected too"; fi
  echo "e2e_off: rejected at $(grep -Eo 'e2e_off\.yaml:[0-9]+:[0-9]+' "$work/check.out" | head -1)"
  ;;
cyclone_record)
  [ -x "$helper" ] || { echo "SKIP: finhil_cyclone_sub not built"; exit 77; }
  part="rec-$$"
  "$bindir/finhil-plant" --domain "$dom" --partition "$part" --no-realtime-defaults >"$work/plant.log" 2>&1 & pids+=($!)
  "$bindir/finhil-controller" --domain "$dom" --partition "$part" --no-realtime-defaults >"$work/controller.log" 2>&1 & pids+=($!)
  export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces><AllowMulticast>true</AllowMulticast><MulticastTimeToLive>1</MulticastTimeToLive></General></Domain></CycloneDDS>'
  FINHIL_DDS_DOMAIN=$dom FINHIL_DDS_PARTITION=$part "$helper" --record 3 45000 "$work/cyc.ready" >"$work/cyc.out" 2>&1 & cyc=$!; pids+=($cyc)
  for _ in $(seq 1 300); do [ -e "$work/cyc.ready" ] && break; sleep 0.05; done
  [ -e "$work/cyc.ready" ] || fail "the Cyclone recorder did not match the nodes' result writers"
  bench "$suites/lockstep3.yaml" --can-port "$port" --attach --partition "$part" --out "$work/out" -q >"$work/bench.out" 2>&1; rc=$?
  [ "$rc" -eq 0 ] || fail "bench exit $rc: $(tail -5 "$work/bench.out")"
  wait "$cyc"; crc=$?
  cat "$work/cyc.out"
  [ "$crc" -eq 0 ] || fail "the Cyclone recorder missed runs"
  ;;
esac
echo "integrity_e2e[$case_]: PASS"
