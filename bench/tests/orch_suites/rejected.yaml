# Test suite for the orchestrator's ERROR classification (bench/tests/orch_e2e.sh): a plan the controller node
# must reject (robust output control with a gamma far below the bound of eq. (44)), next to a good run.
suite: orch_rejected
description: One plan the controller node rejects, one it runs

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: lockstep
  control_period_s: 0.001
  duration_s: 0.5
  settle_time_s: 0.25
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  - name: gamma_too_small
    description: gamma = 1e-6 violates (32)/(44) - the design is refused, the run is REJECTED (an ERROR)
    controller: {name: robust_output, params: {gamma: 0.000001, C1: 0.2, C2: 10}}
    expect: pass
  - name: good
    description: a normal run after the rejected one (the nodes keep serving)
    controller: {name: robust_full_state}
    expect: pass
