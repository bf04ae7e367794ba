#!/usr/bin/env bash
# End-to-end tests of `finhil bench run` with real finhil-plant / finhil-controller processes, DDS (loopback
# profile) and the udp CAN bus on 127.0.0.1, lockstep unless stated.
#   orch_e2e.sh CASE FINHIL WORKDIR
# CASE: paper | bad_suite | error_classes | kill9_resume | shard | j2_equivalence | html
# Exit 0 pass, 1 fail, 77 skip (node executables not built / chromium missing).
set -uo pipefail
case_="$1"; finhil="$2"; work="$3/$case_"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
check="/usr/bin/python3 $here/orch_check.py"
bindir="${FINHIL_NODE_BIN_DIR:-$(dirname "$finhil")}"   # env: use nodes built elsewhere
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
need_nodes() {
  [ -x "$bindir/finhil-plant" ] && [ -x "$bindir/finhil-controller" ] ||
    { echo "SKIP: $bindir/finhil-plant or finhil-controller not built"; exit 77; }
}
# Each case its own DDS domains and CAN ports (the cases may run while other tests use DDS too).
case "$case_" in
  paper) dom=180; port=45100 ;; bad_suite) dom=181; port=45110 ;; error_classes) dom=182; port=45120 ;;
  kill9_resume) dom=185; port=45140 ;; shard) dom=187; port=45150 ;; j2_equivalence) dom=190; port=45160 ;;
  html) dom=194; port=45180 ;; *) echo "unknown case $case_"; exit 2 ;;
esac
bench() { "$finhil" bench run --domain "$dom" --can-port "$port" --bin-dir "$bindir" "$@"; }

case "$case_" in
paper)
  need_nodes
  t0=$(date +%s.%N)
  bench scenarios/paper.yaml --out "$work/out" --progress plain; rc=$?
  echo "wall: $(echo "$(date +%s.%N) - $t0" | bc) s"
  [ $rc -eq 0 ] || fail "exit $rc, expected 0 (every run meets its expect)"
  for f in junit.xml report.json report.html summary.md; do [ -s "$work/out/$f" ] || fail "no $f"; done
  $check complete "$work/out" || exit 1
  $check paper "$work/out" || exit 1
  $check clean "$work/out" || exit 1
  grep -q '<testcase' "$work/out/junit.xml" || fail "junit has no testcase"
  [ "$(grep -c '<testcase' "$work/out/junit.xml")" -eq 4 ] || fail "junit: expected 4 testcases"
  [ ! -e "$work/out/.finhil-bench.nodes" ] || fail "node registry left after a clean exit"
  ;;

bad_suite)
  # Nothing may run: the output directory is not even created. No nodes needed.
  printf 'suite: bad\nscenarios:\n  - name: x\n    duration_s: 1\n    bogus_key: 3\n' > "$work/bad.yaml"
  printf 'suite: neg\nscenarios:\n  - name: x\n    duration_s: -1\n' > "$work/neg.yaml"
  for args in "$work/bad.yaml" "scenarios/paper.yaml $work/bad.yaml" "$work/neg.yaml" "$work/missing.yaml"; do
    # shellcheck disable=SC2086
    bench $args --out "$work/out" --plant-exe /nonexistent >"$work/stdout" 2>"$work/stderr"; rc=$?
    [ $rc -eq 2 ] || fail "$args: exit $rc, expected 2"
    [ ! -e "$work/out" ] || fail "$args: output directory created (something ran)"
    grep -q "nothing run" "$work/stderr" || fail "$args: no 'nothing run' in: $(cat "$work/stderr")"
  done
  grep -Eq 'bad\.yaml:5:[0-9]+: .*bogus_key' "$work/stderr" 2>/dev/null || true
  bench "$work/bad.yaml" --out "$work/out" 2>"$work/stderr"
  grep -Eq 'bad\.yaml:[0-9]+:[0-9]+: .*bogus_key' "$work/stderr" || fail "no file:line:col for the unknown key: $(cat "$work/stderr")"
  bench scenarios/paper.yaml --out "$work/out" --shard 3/2 2>"$work/stderr"; rc=$?
  [ $rc -eq 2 ] || fail "--shard 3/2: exit $rc"
  bench scenarios/paper.yaml --out "$work/out" -j 0 2>"$work/stderr"; rc=$?
  [ $rc -eq 2 ] || fail "-j 0: exit $rc"
  echo "bad suites: exit 2, nothing run"
  ;;

error_classes)
  need_nodes
  # (a) missing node executable: every run ERROR (infrastructure: exit 2), never PASS
  bench bench/tests/orch_suites/rejected.yaml --out "$work/missing" --plant-exe /nonexistent/finhil-plant \
    --progress plain; rc=$?
  [ $rc -eq 2 ] || fail "missing binary: exit $rc, expected 2"
  $check outcome "$work/missing" orch_rejected error "/nonexistent/finhil-plant' not found" || exit 1
  grep -q '<error' "$work/missing/junit.xml" || fail "missing binary: junit has no <error>"
  # (b) a plan the controller rejects: REJECTED (an ERROR, exit 1); the nodes then run the next plan
  bench bench/tests/orch_suites/rejected.yaml --out "$work/rejected" --progress plain; rc=$?
  [ $rc -eq 1 ] || fail "rejected plan: exit $rc, expected 1"
  $check outcome "$work/rejected" gamma_too_small rejected "gamma" || exit 1
  $check outcome "$work/rejected" good completed "" || exit 1
  grep -q 'verdict="ERROR"\|ERROR' "$work/rejected/junit.xml" || fail "rejected: junit does not say ERROR"
  # (c) the controller node killed -9 mid-run (real time): ERROR naming the cause, nothing hangs
  "$finhil" bench run --domain "$dom" --can-port "$port" --bin-dir "$bindir" bench/tests/orch_suites/realtime_long.yaml \
    --out "$work/crash" --json-lines >"$work/crash.jsonl" 2>"$work/crash.err" &
  bpid=$!
  for _ in $(seq 1 300); do grep -q '"run_start"' "$work/crash.jsonl" 2>/dev/null && break; sleep 0.05; done
  sleep 1.2
  cpid=$(pgrep -P "$bpid" -f finhil-controller | head -1)
  [ -n "$cpid" ] || { kill "$bpid"; fail "no controller child of the bench"; }
  kill -9 "$cpid"
  t0=$(date +%s)
  wait "$bpid"; rc=$?
  echo "bench ended $(( $(date +%s) - t0 )) s after kill -9 of the controller, exit $rc"
  [ $rc -eq 1 ] || fail "killed controller: exit $rc, expected 1"
  # live view: the slot's CAN URI and DDS domain/partition are announced before the runs
  grep -q "\"can_uri\":\"udp://239.74.163.2:$port?iface=127.0.0.1\",\"dds_domain\":$dom" "$work/crash.jsonl" ||
    fail "no slot event with the CAN URI and DDS domain in the JSON lines"

  $check outcome "$work/crash" long_realtime error "controller node killed by signal 9" || exit 1
  # (d) per-run timeout
  bench bench/tests/orch_suites/realtime_long.yaml --out "$work/timeout" --timeout 1 --progress plain; rc=$?
  [ $rc -eq 1 ] || fail "timeout: exit $rc, expected 1"
  $check outcome "$work/timeout" long_realtime error "run timeout" || exit 1
  # (e) progress within a run: its simulated time every 0.5 s of wall clock, increasing, near the end at the last
  "$finhil" bench run --domain "$dom" --can-port "$port" --bin-dir "$bindir" bench/tests/orch_suites/realtime_long.yaml \
    --out "$work/progress" --json-lines >"$work/progress.jsonl" 2>"$work/progress.err"
  /usr/bin/python3 - "$work/progress.jsonl" <<'PY' || fail "in-run progress events"
import json, sys
ev = [json.loads(l) for l in open(sys.argv[1]) if '"progress"' in l]
ts = [e["t_sim_s"] for e in ev]
assert len(ev) >= 4, ev
assert all(b >= a for a, b in zip(ts, ts[1:])) and ts[-1] >= 2.5, ts
assert all(e["duration_s"] == 4.0 and e["run_id"].startswith("long_realtime-000-") for e in ev)
assert any(e["eta_s"] is not None for e in ev)
print("progress events:", len(ev), "t_sim", ts[0], "...", ts[-1])
PY
  [ -z "$(pgrep -f "finhil-(plant|controller) --domain $dom ")" ] || fail "node processes left behind"
  ;;

kill9_resume)
  need_nodes
  out="$work/out"
  "$finhil" bench run --domain "$dom" --can-port "$port" --bin-dir "$bindir" scenarios/robustness.yaml --out "$out" \
    --json-lines >"$work/first.jsonl" 2>"$work/first.err" &
  bpid=$!
  for _ in $(seq 1 600); do [ "$(grep -c '"run_end"' "$work/first.jsonl" 2>/dev/null)" -ge 3 ] && break; sleep 0.05; done
  kill -9 "$bpid"; wait "$bpid" 2>/dev/null
  ended=$(grep '"run_end"' "$work/first.jsonl" | /usr/bin/python3 -c 'import sys,json; print(" ".join(json.loads(l)["run_id"] for l in sys.stdin))')
  echo "killed after: $ended"
  [ -n "$ended" ] || fail "no run finished before the kill"
  [ -e "$out/.finhil-bench.nodes" ] || fail "no node registry after kill -9"
  orphans=$(/usr/bin/python3 -c 'import json,sys; print(" ".join(str(n["pid"]) for n in json.load(open(sys.argv[1]))["nodes"]))' "$out/.finhil-bench.nodes")
  echo "orphaned nodes: $orphans"
  # completed runs are complete on disk right after the kill; their bytes are kept for the comparison
  # shellcheck disable=SC2086
  $check hashes "$out" "$work/hashes.json" $ended || exit 1
  for id in $ended; do d=$(find "$out" -type d -name "$id"); [ -f "$d/run.json" ] || fail "$id: no run.json after kill"; done
  # the re-run (resume) starts clean: leftovers killed, stale removed, completed runs untouched
  bench scenarios/robustness.yaml --out "$out" --resume --progress plain 2>&1 | tee "$work/second.err"; rc=${PIPESTATUS[0]}
  echo "re-run exit $rc"
  for p in $orphans; do [ ! -e "/proc/$p" ] || [ "$(cat /proc/$p/comm 2>/dev/null)" = "" ] || ! grep -q finhil "/proc/$p/cmdline" 2>/dev/null || fail "orphan node $p still alive"; done
  $check same-hashes "$out" "$work/hashes.json" || exit 1
  $check clean "$out" || exit 1
  $check complete "$out" || exit 1
  n=$(/usr/bin/python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["runs"]))' "$out/report.json")
  [ "$n" -eq 20 ] || fail "report has $n runs, expected 20"
  # and without --resume the same suite re-runs everything over the old records
  bench scenarios/paper.yaml --out "$out" --progress quiet; rc=$?
  $check complete "$out" || exit 1
  ;;

shard)
  need_nodes
  CI_NODE_INDEX=1 CI_NODE_TOTAL=2 bench scenarios/paper.yaml --out "$work/a" --progress plain; ra=$?
  SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=2 bench scenarios/paper.yaml --out "$work/b" --progress plain; rb=$?
  bench scenarios/paper.yaml --out "$work/c" --shard 2/2 --progress quiet; rc_=$?
  echo "shard exits: $ra $rb $rc_"
  for d in a b c; do $check complete "$work/$d" || exit 1; done
  ia=$($check verdicts "$work/a" | cut -d' ' -f1 | sort); ib=$($check verdicts "$work/b" | cut -d' ' -f1 | sort)
  ic=$($check verdicts "$work/c" | cut -d' ' -f1 | sort)
  [ "$ib" = "$ic" ] || fail "SLURM task 1 of 2 and --shard 2/2 differ"
  [ -z "$(comm -12 <(echo "$ia") <(echo "$ib"))" ] || fail "shards overlap"
  [ "$(printf '%s\n%s\n' "$ia" "$ib" | sort | wc -l)" -eq 4 ] || fail "shards do not cover the 4 runs"
  "$finhil" report merge "$work/a" "$work/b" --out "$work/merged" --format junit,json,md; rm_=$?
  [ $rm_ -le 2 ] && [ -s "$work/merged/report.json" ] || fail "report merge: exit $rm_"
  n=$(/usr/bin/python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["runs"]))' "$work/merged/report.json")
  [ "$n" -eq 4 ] || fail "merged report has $n runs"
  echo "shards: [$ia] + [$ib] merged: $n runs"
  ;;

j2_equivalence)
  need_nodes
  t0=$(date +%s.%N)
  bench scenarios/paper.yaml scenarios/robustness.yaml --out "$work/j1" -j 1 --progress plain; r1=$?
  t1=$(date +%s.%N)
  bench scenarios/paper.yaml scenarios/robustness.yaml --out "$work/j2" -j 2 --progress plain; r2=$?
  t2=$(date +%s.%N)
  echo "wall -j1: $(echo "$t1 - $t0" | bc) s, -j2: $(echo "$t2 - $t1" | bc) s"
  [ $r1 -eq $r2 ] || fail "exit -j1 $r1, -j2 $r2"
  $check complete "$work/j1" || exit 1
  $check complete "$work/j2" || exit 1
  diff <($check verdicts "$work/j1") <($check verdicts "$work/j2") || fail "verdicts differ between -j 1 and -j 2"
  $check same-truth "$work/j1" "$work/j2" || exit 1
  ;;

html)
  need_nodes
  command -v chromium >/dev/null || { echo "SKIP: chromium not installed"; exit 77; }
  bench scenarios/paper.yaml --out "$work/out" --format html,json --progress quiet; rc=$?
  echo "bench exit $rc (verdicts are the paper case's business)"
  [ -s "$work/out/report.html" ] || fail "no report.html"
  /usr/bin/python3 "$here/orch_html_check.py" "$work/out/report.html" || exit 1
  ;;
esac
echo "PASS: $case_"
