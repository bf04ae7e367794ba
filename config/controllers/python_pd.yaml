# The Python SDK's example PD controller (tools/controller_sdk/examples/pd.py) as the controller under test.
# kind external: the bench starts no controller node; whatever answers on the bus as the Controller node (id 2)
# is tested. Start it first, on the bench's bus (slot 0: udp://239.74.163.2:<--can-port>, default 43113):
#   tools/netns/confine.sh -- /usr/bin/python3 tools/controller_sdk/examples/pd.py --port 43113
# (python-can joins its multicast group on the default-route interface: run it in a namespace whose only
# multicast route is loopback, as confine.sh sets up.)
schema: finhil.controller/1
name: python_pd
description: PD + reference feed-forward on FIN_CMD, written with tools/controller_sdk (Python, python-can)
kind: external
bus: slot                     # the bench's per-slot bus (or udp://GROUP:PORT?iface=ADDR, socketcan:IFACE)
uses_tachometer: true         # it reads TACH: runs need the tachometer capability
time_modes: [lockstep, realtime]
lockstep:
  answer_deadline_s: 0.2      # AMP_CMD(k) within 0.2 s (wall clock) of SYNC(k), else "controller timeout at tick k"
prerun:
  window_s: 1.0               # a fresh, Operational HB_CONTROLLER within 1 s; no AMP_CMD enable before the run
# no certificate: the PD claims none, so certificate criteria in a suite are an error at check time
