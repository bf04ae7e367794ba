suite: bad
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  controller: {name: pid}
  duration_s: 0.5
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
  - name: a
    time_mode: fast
