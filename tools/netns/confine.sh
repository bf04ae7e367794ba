#!/usr/bin/env bash
# finhil's own loopback-confinement harness for tests (no dependency outside the repository).
#
#   tools/netns/confine.sh [--capture] [--skip-code N] -- CMD [ARG...]
#
# Creates a private network namespace "host" with lo up and a veth "lan0" (10.77.0.1/24, default route via a
# dead peer in a second namespace), runs CMD inside it with a multicast route on lo (224.0.0.0/4 dev lo, so
# python-can's udp_multicast — which joins on the default-route interface — stays on loopback too), and with
# --capture records every packet on the peer side of lan0 with tcpdump. Exit status:
#   CMD's status; 3 when --capture saw any packet on lan0; the --skip-code (default 77) when namespaces
#   cannot be created (not root, no iproute2/tcpdump): CTest maps that to SKIPPED via SKIP_RETURN_CODE.
# Needs root, iproute2, tcpdump. Cleans up on every exit path.
set -u
capture=0
skip=77
while [ $# -gt 0 ]; do
  case "$1" in
    --capture) capture=1; shift ;;
    --skip-code) skip="$2"; shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
[ $# -gt 0 ] || { echo "confine: no command (see --help)" >&2; exit 2; }
if [ "$(id -u)" -ne 0 ] || ! command -v ip >/dev/null; then
  echo "confine: SKIP — needs root and iproute2 to create network namespaces" >&2; exit "$skip"
fi
if [ $capture = 1 ] && ! command -v tcpdump >/dev/null; then
  echo "confine: SKIP — --capture needs tcpdump" >&2; exit "$skip"
fi
tag="fh$$$RANDOM"; tag=${tag:0:12}
ns="${tag}h"; peer="${tag}p"; cap=$(mktemp /tmp/finhil-confine.XXXXXX.pcap)
tdpid=""
cleanup() {
  if [ -n "$tdpid" ]; then kill "$tdpid" 2>/dev/null; wait "$tdpid" 2>/dev/null; fi
  ip netns del "$ns" 2>/dev/null; ip netns del "$peer" 2>/dev/null; rm -f "$cap"
}
trap cleanup EXIT INT TERM
if ! ip netns add "$ns" 2>/dev/null || ! ip netns add "$peer" 2>/dev/null; then
  echo "confine: SKIP — cannot create network namespaces here" >&2; exit "$skip"
fi
ip -n "$ns" link set lo up
ip link add "${tag}a" netns "$ns" type veth peer name "${tag}b" netns "$peer" || { echo "confine: cannot create veth" >&2; exit 2; }
ip -n "$ns" link set "${tag}a" name lan0
ip -n "$ns" addr add 10.77.0.1/24 dev lan0
ip -n "$ns" link set lan0 up
ip -n "$ns" route add default via 10.77.0.2 dev lan0
ip -n "$ns" route add 224.0.0.0/4 dev lo
ip -n "$peer" addr add 10.77.0.2/24 dev "${tag}b"
ip -n "$peer" link set "${tag}b" up
for n in "$ns" "$peer"; do ip netns exec "$n" sysctl -q -w net.ipv6.conf.all.disable_ipv6=1 >/dev/null 2>&1; done
if [ $capture = 1 ]; then
  ip netns exec "$peer" tcpdump -i "${tag}b" -n -U -w "$cap" >/dev/null 2>&1 &
  tdpid=$!
  sleep 1
fi
ip netns exec "$ns" "$@"
rc=$?
if [ $capture = 1 ]; then
  sleep 1; kill "$tdpid" 2>/dev/null; wait "$tdpid" 2>/dev/null; tdpid=""
  n=$(tcpdump -n -r "$cap" 2>/dev/null | grep -vc 'ARP, Request' || true)
  if [ "${n:-0}" -gt 0 ]; then
    echo "confine: FAIL — $n packet(s) left loopback onto lan0:" >&2
    tcpdump -n -r "$cap" 2>/dev/null | head -n 10 >&2
    exit 3
  fi
  echo "confine: nothing left loopback (captured 0 packets on lan0)" >&2
fi
exit $rc
