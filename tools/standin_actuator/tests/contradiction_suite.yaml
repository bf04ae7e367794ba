# A suite that contradicts every shipped profile: the reference peaks at 29 deg, beyond the 28 deg soft limit.
suite: contradiction
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  time_mode: realtime
  duration_s: 1.0
  controller: {name: robust_observer}
scenarios:
  - name: too_big
    reference: {kind: sine, axis: fin, amplitude_deg: 20, offset_deg: 9, frequency_hz: 0.5}
