# Test suite for the orchestrator's ERROR classification (bench/tests/orch_e2e.sh): one real-time run long
# enough to kill its controller node mid-run or to hit a short --timeout.
suite: orch_realtime
description: One 4 s real-time run (robust full state) for supervision tests

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.2

scenarios:
  - name: long_realtime
    description: 4 s sine on the fin, real time
    duration_s: 4.0
    settle_time_s: 1.0
    controller: {name: robust_full_state}
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 1}
    expect: pass
