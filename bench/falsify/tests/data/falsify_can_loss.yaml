# CAN loss in the search space (bench/falsify/tests/can_loss_test.sh): the in-process loop has no bus, so every
# evaluation is a bench run (lockstep, real processes, the bench's drop fault on the udp bus). Short runs.
suite: falsify_can_loss
defaults:
  plant: {card: ../../../../config/plant/reference_fin.yaml}
  duration_s: 0.6
  settle_time_s: 0.3
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  - name: full_state_can_loss
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04}
    search: {d1: box, can_loss: {rate_max: 0.2}, budget: 3}
