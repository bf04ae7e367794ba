# One real-time tracking run against the stand-in actuator, for the loop-latency and fault-reset tests
# (tools/standin_actuator/tests/latency_test.sh): the bench's measure of AMP_CMD → applied (ACT_APPLIED echo),
# the implicit loop_latency_ms_max of one control period, and the report of a pre-run fault reset.
suite: latency
description: Real-time tracking run for the stand-in loop-latency and fault-reset tests
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.3
  duration_s: 1.5
  settle_time_s: 0.5
  controller: {name: robust_full_state}
  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}
  criteria: {margin_min: null, deadline_misses_max: 100000, e2e_errors_max: 100000}
scenarios:
  - name: track
    description: 4 deg / 1 Hz sine on the fin, full-state feedback (POT + TACH)
