# One real-time run of the full-state controller (it reads POT and TACH) against the stand-in actuator, for
# the sensor tests (tools/standin_actuator/tests/sensor_test.sh): calibration, plausibility, fault reset.
# Two whole periods of the sine, so the true fin angle averages to 0 when the controller reads the right angle.
suite: sensors
description: Real-time tracking run for the stand-in sensor tests (calibration, stuck pot, names, fault reset)
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.3
  duration_s: 2.0
  settle_time_s: 0.5
  controller: {name: robust_full_state}
  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}
  criteria: {margin_min: null, deadline_misses_max: 100000, e2e_errors_max: 100000}
scenarios:
  - name: track
    description: 4 deg / 1 Hz sine on the fin, full-state feedback (POT + TACH)
