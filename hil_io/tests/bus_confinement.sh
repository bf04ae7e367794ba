#!/usr/bin/env bash
# Loopback confinement of the udp backend, proven by a capture on a veth "LAN" inside a network namespace
# (tools/netns/confine.sh --capture: exit 3 when any packet appeared on lan0).
#   1. finhil can log + send on python-can's default group (udp://): nothing may appear on lan0.
#   2. control: the same with iface=10.77.0.1 (the namespace's own veth) MUST be caught (exit 3) — shows the
#      capture would see a leak. (Stays inside the test's namespaces: allowed by the network rule.)
# Exit 0 ok, 1 failed, 77 when namespaces cannot be created.
set -u
finhil="$1"
confine="$(dirname "$0")/../../tools/netns/confine.sh"
log=$(mktemp /tmp/finhil-confine-log.XXXXXX)
trap 'rm -f "$log"' EXIT
bash "$confine" --capture -- bash -c "
  '$finhil' can log udp:// '$log' --count 20 --duration 10 --quiet & lp=\$!
  sleep 0.5
  '$finhil' can send udp:// 181#0102030405060708 --repeat 20 || exit 1
  wait \$lp"
rc=$?
[ $rc -eq 77 ] && { echo "SKIP: cannot create network namespaces"; exit 77; }
[ $rc -eq 3 ] && { echo "FAIL: frames leaked onto the veth"; exit 1; }
[ $rc -ne 0 ] && { echo "FAIL: loopback run failed ($rc)"; exit 1; }
n=$(wc -l < "$log")
[ "$n" -eq 20 ] || { echo "FAIL: logged $n of 20 frames inside the namespace"; exit 1; }
echo "ok: 20 frames on loopback, 0 packets on lan0"
bash "$confine" --capture -- "$finhil" can send "udp://?iface=10.77.0.1" 181#01 --repeat 5 2>/dev/null
rc=$?
[ $rc -eq 3 ] || { echo "FAIL: control run on the veth was not detected by the capture (rc $rc)"; exit 1; }
echo "ok: control run on lan0 was detected (exit 3)"
exit 0
