scenarios:
  - name: a
    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3, hold_s: 1}
