#!/usr/bin/env bash
# DDS-Security end to end (docs/dds-qos.md "Security"), with real bench and node processes.
#   security_e2e.sh FINHIL_BINARY WORK_DIR CASE
# CASE:
#   paper    the paper suite (lockstep) with --security: every run PASSes, both nodes ran DDS-Security, the
#            report records it. Domain 146, CAN udp port 46400.
#   foreign  a victim bench runs the paper suite with its own nodes; meanwhile a bench with an identity of a
#            second CA attaches to the victim's partition: it gets no nodes (its error says so) and the victim's
#            runs all PASS; so does a stock bench without an identity at the same time. Domain 147, CAN udp
#            ports 46410 (victim) / 46411 / 46412.
#   observer long-lived secure nodes (the plant's directory from its config file); an attach as "observer" (no publish rights) cannot publish a plan (exit 2,
#            the error names the topic), then an attach as "bench" with the same directory runs the suite
#            (control: the same nodes are reachable). Domain 148, CAN udp port 46430.
#   tamper   init refuses an existing directory (exit 2); one byte of the bench's signed permissions changed: bench run refuses at start (exit 2, the error
#            names the file, no --out created); the same for a node's permissions and finhil-plant.
#            Domain 149, CAN udp port 46440.
set -uo pipefail
FINHIL=$1
WORK=$2
CASE=$3
BIN=$(dirname "$FINHIL")
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
PY=/usr/bin/python3
rm -rf "$WORK"
mkdir -p "$WORK"
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }

# The first scenario of the paper suite alone (a short suite for the attach cases).
one_scenario() {
  $PY - "$ROOT/scenarios/paper.yaml" "$1" <<'PYEOF'
import os, sys, yaml
src, dst = sys.argv[1], sys.argv[2]
s = yaml.safe_load(open(src))
s["scenarios"] = s["scenarios"][:1]
card = s["defaults"]["plant"]["card"]
s["defaults"]["plant"]["card"] = os.path.normpath(os.path.join(os.path.dirname(src), card))
s["suite"] = "paper_one"
yaml.safe_dump(s, open(dst, "w"), sort_keys=False)
PYEOF
}

# check_report OUT N: N runs in OUT/report.json, all PASS
check_report() {
  $PY - "$1/report.json" "$2" <<'PYEOF'
import json, sys
r = json.load(open(sys.argv[1]))
v = [x["verdict"] for x in r["runs"]]
print("verdicts:", v)
sys.exit(0 if len(v) == int(sys.argv[2]) and all(x == "PASS" for x in v) else 1)
PYEOF
}

"$FINHIL" security init "$WORK/sec" >/dev/null || fail "security init"
"$FINHIL" security check "$WORK/sec" >/dev/null || fail "security check of a fresh directory"

case $CASE in
paper)
  "$FINHIL" bench run "$ROOT/scenarios/paper.yaml" -o "$WORK/out" --domain 146 --can-port 46400 -q \
    --security "$WORK/sec" >"$WORK/bench.log" 2>&1 || { cat "$WORK/bench.log"; fail "secure paper suite exit $?"; }
  check_report "$WORK/out" 4 || fail "not 4 PASS"
  grep -rq "DDS-Security as plant" "$WORK/out/paper" || fail "the plant did not run DDS-Security"
  grep -rq "DDS-Security as controller" "$WORK/out/paper" || fail "the controller did not run DDS-Security"
  $PY -c "import json,sys; d=json.load(open(sys.argv[1]))['metadata']['dds']['security']; sys.exit(0 if d['role']=='bench' else 1)" \
    "$WORK/out/report.json" || fail "report.json metadata.dds.security missing"
  ;;
foreign)
  "$FINHIL" security init "$WORK/foreign" >/dev/null || fail "second CA"
  one_scenario "$WORK/one.yaml"
  "$FINHIL" bench run "$ROOT/scenarios/paper.yaml" -o "$WORK/victim" --domain 147 --can-port 46410 -q \
    --security "$WORK/sec" >"$WORK/victim.log" 2>&1 &
  VICTIM=$!
  PIDS+=("$VICTIM")
  # the victim's nodes are up once a node log says ready; the attacker targets the victim's partition
  for _ in $(seq 1 200); do grep -rqs "ready (domain 147" "$WORK/victim" && break; sleep 0.05; done
  # at the same time, a stock bench without any identity (the unauthenticated attach)
  "$FINHIL" bench run "$WORK/one.yaml" -o "$WORK/plain" --domain 147 --can-port 46412 --attach \
    --partition "finhil-$VICTIM" --startup-timeout 4 -q >"$WORK/plain.log" 2>&1 &
  PLAIN=$!
  rc=0
  "$FINHIL" bench run "$WORK/one.yaml" -o "$WORK/attacker" --domain 147 --can-port 46411 --attach \
    --partition "finhil-$VICTIM" --startup-timeout 4 -q --security "$WORK/foreign" >"$WORK/attacker.log" 2>&1 || rc=$?
  cat "$WORK/attacker.log" | tail -5
  [ "$rc" -ne 0 ] || fail "the foreign identity's bench exited 0"
  prc=0
  wait "$PLAIN" || prc=$?
  [ "$prc" -ne 0 ] || fail "the bench without an identity exited 0"
  grep -rqs "nodes not ready" "$WORK/plain" || fail "the bench without an identity: no 'nodes not ready'"
  grep -q "nodes not ready" "$WORK/attacker.log" || grep -rq "nodes not ready" "$WORK/attacker" || fail "no 'nodes not ready'"
  grep -rqs "only nodes whose identity the CA of that directory signed are discovered" "$WORK/attacker" "$WORK/attacker.log" \
    || fail "the error does not say that the identity was not accepted"
  wait "$VICTIM"; vrc=$?
  [ "$vrc" -eq 0 ] || { cat "$WORK/victim.log"; fail "victim exit $vrc"; }
  check_report "$WORK/victim" 4 || fail "the victim's runs were affected"
  ! grep -rqs "paper_one" "$WORK/victim" || fail "the attacker's plan reached the victim's records"
  ;;
observer)
  one_scenario "$WORK/one.yaml"
  P=secnodes-$$
  printf 'security_dir: %s\n' "$WORK/sec" >"$WORK/plant.yaml"   # the plant by its config file, the controller by flag
  "$BIN/finhil-plant" --config "$WORK/plant.yaml" --domain 148 --partition "$P" --node-name plant >"$WORK/plant.log" 2>&1 &
  PIDS+=($!)
  "$BIN/finhil-controller" --domain 148 --partition "$P" --node-name controller --security "$WORK/sec" \
    >"$WORK/controller.log" 2>&1 &
  PIDS+=($!)
  rc=0
  "$FINHIL" bench run "$WORK/one.yaml" -o "$WORK/obs" --domain 148 --can-port 46430 --attach --partition "$P" \
    --startup-timeout 10 -q --security "$WORK/sec" --security-role observer >"$WORK/obs.log" 2>&1 || rc=$?
  tail -3 "$WORK/obs.log"
  [ "$rc" -eq 2 ] || fail "observer attach: exit $rc, expected 2"
  grep -rqs "cannot create a writer on finhil/plan: not permitted to publish" "$WORK/obs.log" "$WORK/obs" \
    || fail "the observer's error does not name the plan topic"
  "$FINHIL" bench run "$WORK/one.yaml" -o "$WORK/ok" --domain 148 --can-port 46430 --attach --partition "$P" \
    --startup-timeout 20 -q --security "$WORK/sec" >"$WORK/ok.log" 2>&1 || { cat "$WORK/ok.log"; fail "bench attach exit $?"; }
  check_report "$WORK/ok" 1 || fail "the bench identity's attach did not PASS"
  grep -q "DDS-Security as plant" "$WORK/plant.log" || fail "the plant (config key security_dir) did not run DDS-Security"
  ;;
tamper)
  one_scenario "$WORK/one.yaml"
  rc=0
  "$FINHIL" security init "$WORK/sec" >"$WORK/init.log" 2>&1 || rc=$?
  [ "$rc" -eq 2 ] && grep -q "$WORK/sec: exists and is not empty (use --force" "$WORK/init.log" \
    || fail "security init over an existing directory: exit $rc, $(cat "$WORK/init.log")"
  cp -a "$WORK/sec" "$WORK/sec-node"
  pf=$WORK/sec/bench.permissions.p7s
  $PY - "$pf" <<'PYEOF'
import sys
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
i = b.index(b"finhil/plan")
b[i + 7] ^= 0x20  # one byte: finhil/Plan
open(p, "wb").write(bytes(b))
PYEOF
  rc=0
  "$FINHIL" bench run "$WORK/one.yaml" -o "$WORK/out" --domain 149 --can-port 46440 -q --security "$WORK/sec" \
    >"$WORK/bench.log" 2>&1 || rc=$?
  cat "$WORK/bench.log"
  [ "$rc" -eq 2 ] || fail "tampered permissions: exit $rc, expected 2"
  grep -q "$pf: the S/MIME signature does not verify" "$WORK/bench.log" || fail "the error does not name $pf"
  [ ! -e "$WORK/out" ] || fail "--out was created"
  "$FINHIL" security check "$WORK/sec" >"$WORK/check.log" && fail "security check passed a tampered directory"
  grep -q "FAIL $pf" "$WORK/check.log" || fail "security check does not name $pf"
  # a node's permissions: the node refuses to start, naming its file
  np=$WORK/sec-node/plant.permissions.p7s
  $PY -c "import sys; p=sys.argv[1]; b=bytearray(open(p,'rb').read()); i=b.index(b'<default>DENY'); b[i+9]^=1; open(p,'wb').write(bytes(b))" "$np"
  rc=0
  timeout 20 "$BIN/finhil-plant" --domain 149 --partition "t-$$" --security "$WORK/sec-node" --once >"$WORK/plant.log" 2>&1 || rc=$?
  cat "$WORK/plant.log"
  [ "$rc" -eq 2 ] || fail "finhil-plant with tampered permissions: exit $rc, expected 2"
  grep -q "$np" "$WORK/plant.log" || fail "finhil-plant's error does not name $np"
  ;;
*) echo "security_e2e.sh: unknown case '$CASE'" >&2; exit 2 ;;
esac
echo "PASS: $CASE"
