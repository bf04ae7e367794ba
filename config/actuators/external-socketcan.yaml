# finhil actuator profile — a real fin-actuator ECU on SocketCAN can0 (1 Mbit/s classic CAN), implementing
# docs/actuator-contract.md. Edit the bus, sensor ranges and rates to match the hardware's data sheet.
schema: finhil.actuator/1
name: external-socketcan
description: real fin actuator ECU on socketcan:can0
kind: external
bus: "socketcan:can0"
node_id: 1
capabilities:
  tachometer: true
  load_rig: false         # set true when a dynamometer driver subscribes to finhil/load_command
load_rig:
  topic: finhil/load_command
sensor_source: angle      # the controller reads Pot_Angle/Tach_Speed (your ECU's calibration); counts: the keys below
potentiometer:
  range_min_deg: -35
  range_max_deg: 35
  rate_hz: 1000
  adc_bits: 12            # calibration of Pot_Counts (used with sensor_source: counts and by `actuator probe`)
  offset_deg: 0
  gain: 1
tachometer:
  rate_hz: 1000
  range_radps: 349
  adc_bits: 12            # signed: +-2047 counts = +-range_radps
  offset_radps: 0
  gain: 1
status_rate_hz: 100
heartbeat_rate_hz: 10
amplifier:
  u_c_max_V: 10
watchdog_s: 0.02
safety:
  soft_limit_deg: 28
  rate_limit_deg_s: 300
  limit_debounce_samples: 1
  ramp_time_s: 0.05
  e2e_burst_errors: 5
  e2e_burst_window_s: 0.1
  heartbeat_timeout_s: 0.3
  sensor_timeout_s: 0.02
  status_timeout_s: 0.1
  prerun_window_s: 0.5
  prerun_min_sensor_frames: 10
  fault_reset: false      # true: the pre-run check resets a Fault latched by an earlier run (Amp_FaultReset)
