# Test suite of bench/tests/integrity_e2e.sh: three short lockstep runs (the robust full-state controller on the
# paper's sine), long enough for a second bench or a rogue CAN sender to act during them.
suite: integrity_lockstep
description: Three 1.5 s lockstep runs for the run-token, bus-integrity and outside-recorder tests

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: lockstep
  control_period_s: 0.001
  duration_s: 1.5
  settle_time_s: 0.5
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  controller: {name: robust_full_state}
  criteria:
    rms_fin_error_deg_max: 0.1
    e2e_errors_max: 0

scenarios:
  - name: run_a
    description: first run
  - name: run_b
    description: second run
  - name: run_c
    description: third run
