# Test suite of bench/tests/integrity_e2e.sh intrusion: the second bench's plan (one run; the victim's nodes ignore it).
suite: integrity_attacker
description: One run, the plan a second bench sends to the first one's nodes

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
