# Test suite of bench/tests/integrity_e2e.sh: two short real-time runs (no false bus-integrity alarm on the wall
# clock of a shared machine; a rogue sender during them).
suite: integrity_realtime
description: Two 1.5 s real-time runs for the bus-integrity tests

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.3
  duration_s: 1.5
  settle_time_s: 0.5
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  controller: {name: robust_full_state}
  criteria:
    deadline_misses_max: 1000   # real time on a shared machine: only the bus is under test here
    e2e_errors_max: 0

scenarios:
  - name: rt_a
    description: first run
  - name: rt_b
    description: second run
