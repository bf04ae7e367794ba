#!/usr/bin/env bash
# tools/netns/multihost.sh — three "hosts" (bench, plant, controller) as network namespaces on a private
# bridge, for running finhil's nodes as if on three machines (docs/nodes.md "Multi-host").
#
#   multihost.sh run BIN_DIR TEST_BIN_DIR [driver args…]   build the hosts, run one lockstep paper run across
#                                                          them (lan DDS profile, udp CAN across the bridge),
#                                                          tear everything down; exit = the driver's
#   multihost.sh up      |  multihost.sh down              keep the hosts for manual use (names printed)
#
# Layout (everything lives INSIDE namespaces; the root namespace gets no interface, address or route):
#   ns fh<id>-sw : bridge br0 (multicast snooping off)
#   ns fh<id>-bench 10.213.7.1/24, fh<id>-plant 10.213.7.2/24, fh<id>-ctl 10.213.7.3/24, each eth0 → br0,
#   with lo up and a multicast route 224.0.0.0/4 on eth0 (DDS discovery 239.255.0.1, CAN group 239.74.163.2).
# Exit 77 when namespaces cannot be created (no root / no CAP_NET_ADMIN / no netns support).
set -u
ID=${FINHIL_MULTIHOST_ID:-$$}
SW=fh$ID-sw; NS_BENCH=fh$ID-bench; NS_PLANT=fh$ID-plant; NS_CTL=fh$ID-ctl
NET=10.213.7
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PIDS=()

down() {
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null; done
  sleep 0.2
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill -9 "$p" 2>/dev/null; done
  for n in "$NS_BENCH" "$NS_PLANT" "$NS_CTL" "$SW"; do ip netns del "$n" 2>/dev/null; done
}

up() {
  ip netns add "$SW" 2>/dev/null || { echo "multihost: cannot create network namespaces (need root / CAP_NET_ADMIN)"; return 77; }
  ip -n "$SW" link set lo up
  ip -n "$SW" link add br0 type bridge mcast_snooping 0 || return 77
  ip -n "$SW" link set br0 up
  local i=1
  for ns in "$NS_BENCH" "$NS_PLANT" "$NS_CTL"; do
    ip netns add "$ns" || return 77
    ip link add name eth0 netns "$ns" type veth peer name p$i netns "$SW" || return 77
    ip -n "$SW" link set p$i master br0
    ip -n "$SW" link set p$i up
    ip -n "$ns" link set lo up
    ip -n "$ns" addr add $NET.$i/24 dev eth0
    ip -n "$ns" link set eth0 up
    ip -n "$ns" route add 224.0.0.0/4 dev eth0
    i=$((i + 1))
  done
  # wait for the links (veth carrier + bridge forwarding state)
  for _ in $(seq 50); do
    ip netns exec "$NS_PLANT" ping -c1 -W1 $NET.3 >/dev/null 2>&1 && break
    sleep 0.1
  done
  return 0
}

cmd=${1:-run}
case "$cmd" in
up)
  up || exit $?
  echo "hosts: $NS_BENCH ($NET.1)  $NS_PLANT ($NET.2)  $NS_CTL ($NET.3)  bridge ns $SW — 'FINHIL_MULTIHOST_ID=$ID $0 down' removes them"
  ;;
down) down ;;
run)
  BIN=$2; TBIN=$3; shift 3
  trap down EXIT
  up || exit $?
  WORK=$(mktemp -d /tmp/finhil-multihost.XXXXXX)
  export FINHIL_DDS_PROFILE=$ROOT/config/dds/lan.xml FINHIL_DDS_DOMAIN=${FINHIL_DDS_DOMAIN:-190}
  PORT=43200
  can() { echo "udp://239.74.163.2:$PORT?iface=$1"; }
  # FINHIL_DDS_INTERFACE per host: lan.xml binds DDS to that address
  ip netns exec "$NS_PLANT" env FINHIL_DDS_INTERFACE=$NET.2 "$BIN/finhil-plant" --once --can "$(can $NET.2)" \
    >"$WORK/plant.log" 2>&1 & PIDS+=($!)
  ip netns exec "$NS_CTL" env FINHIL_DDS_INTERFACE=$NET.3 "$BIN/finhil-controller" --once --can "$(can $NET.3)" \
    >"$WORK/controller.log" 2>&1 & PIDS+=($!)
  cd "$ROOT"
  ip netns exec "$NS_BENCH" env FINHIL_DDS_INTERFACE=$NET.1 "$TBIN/finhil_run_driver" --can "$(can $NET.1)" \
    --candump "$WORK/can.log" --timeout 40 "$@" >"$WORK/run.json" 2>"$WORK/driver.log"
  rc=$?
  cat "$WORK/run.json"
  frames=$(wc -l <"$WORK/can.log" 2>/dev/null || echo 0)
  echo "multihost: driver rc=$rc; the bench host recorded $frames CAN frames across the bridge"
  if [ $rc -ne 0 ]; then tail -20 "$WORK"/*.log; fi
  if [ $rc -eq 0 ] && [ "$frames" -lt 1000 ]; then echo "multihost: too few CAN frames seen by the bench host"; rc=1; fi
  rm -rf "$WORK"
  exit $rc
  ;;
*) echo "usage: $0 run BIN_DIR TEST_BIN_DIR [driver args] | up | down"; exit 2 ;;
esac
