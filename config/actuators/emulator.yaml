# finhil actuator profile — the plant emulator (default of `finhil bench run`). Reference:
# docs/actuator-contract.md §Actuator profiles. The bench starts finhil-plant on the run's slot bus; sensors
# (tachometer present or not, potentiometer range and rates) come from each run's plant card.
schema: finhil.actuator/1
name: emulator
description: finhil-plant (plant emulator, ground truth) on the bench's per-slot udp bus
kind: emulator
bus: slot
node_id: 1
sensors: card
capabilities:
  load_rig: true          # the emulator applies the scenario's load/flow schedule itself
  lockstep: true          # SYNC time master (emulator-only mode)
  sensor_faults: true
  ground_truth: true
watchdog_s: 0.02
safety:
  soft_limit_deg: 28      # |theta_L| soft limit (the reference card's mechanical limit is 30 deg)
  rate_limit_deg_s: 300   # |dtheta_L/dt| soft limit
  limit_debounce_samples: 1
  ramp_time_s: 0.05       # |u_c| -> 0 over 50 ms, then Amp_Enable = 0
  e2e_burst_errors: 5     # 5 E2E errors ...
  e2e_burst_window_s: 0.1 # ... within 100 ms
  heartbeat_timeout_s: 0.5   # 5 heartbeat periods: two lost heartbeats (CAN-loss scenarios) never trip
  sensor_timeout_s: 0.05
  status_timeout_s: 0.1
  prerun_window_s: 0.3
  prerun_min_sensor_frames: 1   # the emulator streams from START on: its first frames suffice
