# One real-time run against an actuator that misbehaves half a second after it was enabled
# (tools/standin_actuator/tests/bench_swap_test.sh): the interlocks must stop the run and disable the amplifier.
suite: interlocks
description: Real-time tracking run for the interlock tests against the stand-in actuator
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.3
  duration_s: 1.5
  settle_time_s: 0.5
  controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}
  criteria: {margin_min: null, deadline_misses_max: 100000, e2e_errors_max: 100000}
scenarios:
  - name: track
    description: 4 deg / 1 Hz sine on the fin
