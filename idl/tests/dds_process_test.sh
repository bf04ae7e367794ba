#!/usr/bin/env bash
# Process-level DDS tests of finhil::dds (run by CTest, usually inside tools/netns/confine.sh --capture).
#   dds_process_test.sh pubsub        TOOL           subscriber first, publisher second: Plan + 3 TelemetryBatch
#   dds_process_test.sh late-joiner   TOOL           publisher writes the plan, subscriber starts 1.5 s later
#   dds_process_test.sh liveliness    TOOL           kill -9 a status publisher; the reader must report it lost
#   dds_process_test.sh stall         TOOL           SIGSTOP a status publisher: reported lost; SIGCONT: alive again
#   dds_process_test.sh cyclone       TOOL CYC_SUB   Cyclone DDS C subscriber receives the Fast DDS samples
#   dds_process_test.sh cyclone-unregister TOOL CYC_SUB  Cyclone sees a NodeStatus instance unregistered by Fast DDS
#   dds_process_test.sh pubsub-udp    TOOL           as pubsub, with localhost.xml minus its SHM transport, so
#                                                    that user data too goes over UDPv4 (127.0.0.1 whitelist)
# Each run uses its own partition (FINHIL_DDS_PARTITION) so that parallel runs on one domain cannot mix.
set -u
mode="$1"; tool="$2"
export FINHIL_DDS_DOMAIN="${FINHIL_DDS_DOMAIN:-42}"
export FINHIL_DDS_PARTITION="test-${mode}-$$-$RANDOM"
run="run-$$"
tmp=$(mktemp -d /tmp/finhil-dds-test.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "dds_process_test[$mode]: FAIL — $*" >&2; for f in "$tmp"/*.out; do [ -f "$f" ] && sed "s|^|  $(basename "$f"): |" "$f" >&2; done; exit 1; }
wait_for_line() {  # file pattern timeout_s
  local i
  for ((i = 0; i < $3 * 20; i++)); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
  return 1
}
echo "dds_process_test[$mode]: domain $FINHIL_DDS_DOMAIN partition $FINHIL_DDS_PARTITION profile ${FINHIL_DDS_PROFILE:-<default>}"

if [ "$mode" = pubsub-udp ]; then
  src="${FINHIL_DDS_PROFILE:-config/dds/localhost.xml}"
  sed '/<userTransports>/,/<\/userTransports>/{/finhil_shm/d}' "$src" >"$tmp/udp-only.xml"
  sed -n '/<userTransports>/,/<\/userTransports>/p' "$tmp/udp-only.xml" | grep -q finhil_shm && fail "could not drop SHM from $src"
  sed -n '/<userTransports>/,/<\/userTransports>/p' "$tmp/udp-only.xml" | grep -q finhil_udp_lo || fail "no UDP transport left in $src"
  export FINHIL_DDS_PROFILE="$tmp/udp-only.xml"
  mode=pubsub
fi

case "$mode" in
  pubsub)
    # Telemetry is volatile: the publisher writes once the subscriber says its reader matched (a writer's
    # match does not imply the reader side has matched yet).
    "$tool" sub --run-id "$run" --batches 3 --timeout-ms 15000 --ready-file "$tmp/sub.ready" >"$tmp/sub.out" 2>&1 & sub=$!; pids+=("$sub")
    "$tool" pub --run-id "$run" --batches 3 --readers 1 --timeout-ms 15000 --wait-file "$tmp/sub.ready" \
      >"$tmp/pub.out" 2>&1 || fail "publisher exited $?"
    wait "$sub" || fail "subscriber exited $?"
    cat "$tmp/sub.out"
    ;;
  late-joiner)
    "$tool" pub --run-id "$run" --batches 0 --linger-ms 20000 >"$tmp/pub.out" 2>&1 & pub=$!; pids+=("$pub")
    wait_for_line "$tmp/pub.out" "PUB plan written" 10 || fail "publisher did not write the plan"
    sleep 1.5   # the plan was written 1.5 s before the subscriber exists
    "$tool" sub --run-id "$run" --batches 0 --timeout-ms 10000 >"$tmp/sub.out" 2>&1 || fail "late subscriber exited $?"
    cat "$tmp/sub.out"
    echo "late joiner got the transient-local plan 1.5 s after it was written"
    ;;
  liveliness)
    "$tool" status-pub --period-ms 100 >"$tmp/pub.out" 2>&1 & pub=$!; pids+=("$pub")
    "$tool" watch-liveliness --timeout-ms 15000 >"$tmp/watch.out" 2>&1 & watch=$!; pids+=("$watch")
    wait_for_line "$tmp/watch.out" "^ALIVE" 10 || fail "the status writer was never reported alive"
    sleep 0.3
    t_kill=$(date +%s%N)
    kill -9 "$pub"
    wait "$watch" || fail "no liveliness loss reported within 15 s of kill -9"
    t_lost=$(awk '/^NOT_ALIVE/ {print $2}' "$tmp/watch.out")
    [ -n "$t_lost" ] || fail "watcher printed no NOT_ALIVE time"
    echo "liveliness: writer killed (-9), reported NOT_ALIVE after $(( (t_lost - t_kill) / 1000000 )) ms (lease 500 ms)"
    command -v fastdds >/dev/null && fastdds shm clean >/dev/null 2>&1
    ;;
  stall)
    "$tool" status-pub --period-ms 100 >"$tmp/pub.out" 2>&1 & pub=$!; pids+=("$pub")
    "$tool" watch-liveliness --recover 1 --timeout-ms 15000 >"$tmp/watch.out" 2>&1 & watch=$!; pids+=("$watch")
    wait_for_line "$tmp/watch.out" "^ALIVE" 10 || fail "the status writer was never reported alive"
    sleep 0.3
    t_stop=$(date +%s%N)
    kill -STOP "$pub"
    wait_for_line "$tmp/watch.out" "^NOT_ALIVE" 10 || { kill -CONT "$pub"; fail "no liveliness loss reported within 10 s of SIGSTOP"; }
    t_cont=$(date +%s%N)
    kill -CONT "$pub"
    wait "$watch" || fail "the writer was not reported alive again after SIGCONT"
    t_lost=$(awk '/^NOT_ALIVE/ {print $2}' "$tmp/watch.out"); t_back=$(awk '/^ALIVE_AGAIN/ {print $2}' "$tmp/watch.out")
    echo "stall: SIGSTOP -> NOT_ALIVE after $(( (t_lost - t_stop) / 1000000 )) ms; SIGCONT -> alive again after $(( (t_back - t_cont) / 1000000 )) ms"
    ;;
  cyclone)
    cyc="$3"
    # Cyclone on lo only. lo lacks the MULTICAST flag, so Cyclone would disable multicast and could miss Fast
    # DDS's SPDP announcements: force it on (multicast="true"), TTL 1. Domain id: "any" = the one dds_create_participant gets.
    export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces><AllowMulticast>true</AllowMulticast><MulticastTimeToLive>1</MulticastTimeToLive></General></Domain></CycloneDDS>'
    "$cyc" "$run" 3 15000 "$tmp/cyclone.ready" >"$tmp/cyc.out" 2>&1 & sub=$!; pids+=("$sub")
    "$tool" pub --run-id "$run" --batches 3 --readers 1 --timeout-ms 15000 --wait-file "$tmp/cyclone.ready" \
      >"$tmp/pub.out" 2>&1 || fail "Fast DDS publisher exited $?"
    wait "$sub" || fail "Cyclone subscriber exited $?"
    cat "$tmp/cyc.out"
    ;;
  cyclone-unregister)
    # A node's clean exit (unregister of its NodeStatus instance) seen by Cyclone: the bounded node_name key
    # (string<11>) makes Fast DDS's key hash the key itself, which Cyclone can turn back into the instance.
    cyc="$3"
    export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces><AllowMulticast>true</AllowMulticast><MulticastTimeToLive>1</MulticastTimeToLive></General></Domain></CycloneDDS>'
    "$cyc" --status-unregister status-pub 15000 "$tmp/cyclone.ready" >"$tmp/cyc.out" 2>&1 & sub=$!; pids+=("$sub")
    "$tool" status-unregister --readers 1 --timeout-ms 15000 --wait-file "$tmp/cyclone.ready" --linger-ms 500 \
      >"$tmp/pub.out" 2>&1 || fail "Fast DDS status writer exited $?"
    wait "$sub" || fail "Cyclone did not see the unregister"
    cat "$tmp/cyc.out"
    ;;
  *) echo "unknown mode $mode" >&2; exit 2 ;;
esac
echo "dds_process_test[$mode]: PASS"
