scenarios:
  - name: a
    sweep: {grid: {d9: [1]}}
