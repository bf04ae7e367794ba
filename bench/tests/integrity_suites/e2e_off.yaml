# A suite that switches the E2E check off without injecting CAN faults: the loader must reject it
# (bench/tests/integrity_e2e.sh e2e_off, file:line:col of the null).
suite: integrity_e2e_off
description: e2e_errors_max dropped without can_faults

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: lockstep
  duration_s: 0.5
  settle_time_s: 0.25
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  controller: {name: robust_full_state}
  criteria:
    e2e_errors_max: 0

scenarios:
  - name: no_e2e
    description: drops the inherited E2E criterion
    criteria:
      e2e_errors_max: null
  - name: with_faults
    description: may drop it, it injects CAN faults itself
    can_faults:
      - {kind: drop, id: any, probability: 0.01}
    criteria:
      e2e_errors_max: null
