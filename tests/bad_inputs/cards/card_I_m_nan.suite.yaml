suite: bad
defaults:
  plant: {card: card_I_m_nan.yaml}
  controller: {name: pid}
  duration_s: 0.5
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
  - name: a
