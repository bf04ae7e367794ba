# finhil actuator profile — the stand-in real actuator (tools/standin_actuator/standin_actuator.py), an
# independent Python implementation of docs/actuator-contract.md on the udp bus. External: the bench starts
# no plant; there is no ground truth (the reporter scores the measured sensor frames).
schema: finhil.actuator/1
name: standin
description: stand-in actuator (python-can udp_multicast + NumPy, own physics) on the default udp group
kind: external
bus: "udp://239.74.163.2:43113?iface=127.0.0.1"
node_id: 1
capabilities:
  tachometer: true
  load_rig: false         # no dynamometer: scenarios with a commanded load are skipped
potentiometer:
  range_min_deg: -35
  range_max_deg: 35
  rate_hz: 1000
tachometer:
  rate_hz: 1000
  range_radps: 349        # 3 V/krpm, +-10 V
status_rate_hz: 100
heartbeat_rate_hz: 10
amplifier:
  u_c_max_V: 10
watchdog_s: 0.05          # the stand-in's own AMP_CMD watchdog (python scheduling on a shared machine)
safety:
  soft_limit_deg: 28
  rate_limit_deg_s: 300
  limit_debounce_samples: 1
  ramp_time_s: 0.05
  e2e_burst_errors: 5
  e2e_burst_window_s: 0.1
  heartbeat_timeout_s: 0.3
  sensor_timeout_s: 0.1   # python sender on a loaded 2-core machine: allow 100 ms gaps before node loss
  status_timeout_s: 0.2
  prerun_window_s: 0.5
  prerun_min_sensor_frames: 10
