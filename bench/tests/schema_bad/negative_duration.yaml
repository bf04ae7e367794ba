scenarios:
  - name: a
    duration_s: -1
