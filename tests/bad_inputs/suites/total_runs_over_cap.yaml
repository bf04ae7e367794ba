suite: bad
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  controller: {name: pid}
  duration_s: 0.5
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
  - name: s0
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s1
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s2
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s3
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s4
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s5
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s6
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s7
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s8
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s9
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
  - name: s10
    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}
