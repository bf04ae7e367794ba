# A small suite for the sharding end-to-end test (reports/tests/check_shards_e2e.py): 8 short lockstep runs of
# two controllers, passing and failing (a criterion set below the measured error), so that shards and their
# merge carry both verdicts.
suite: shards
description: 8 short lockstep runs (0.3 s) for the shard / merge end-to-end test

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  duration_s: 0.3
  settle_time_s: 0.1
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  - name: pid_amplitudes
    description: PID at four amplitudes, loose criteria
    controller: {name: pid}
    criteria: {rms_fin_error_deg_max: 1.0}
    expect: pass
    sweep:
      grid:
        amplitude_deg: [1, 2, 4, 6]

  - name: pid_too_tight
    description: PID with a criterion far below its error (a FAIL that is expected)
    controller: {name: pid}
    criteria: {rms_fin_error_deg_max: 1.0e-6}
    expect: fail
    sweep:
      grid:
        frequency_hz: [1, 2]

  - name: output_amplitudes
    description: robust output control at two amplitudes
    controller: {name: robust_output, params: {C1: 0.2}}
    criteria: {rms_fin_error_deg_max: 1.0}
    expect: pass
    sweep:
      grid:
        amplitude_deg: [2, 5]
