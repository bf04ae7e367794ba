scenarios:
  - name: a
    can_faults: [{kind: drop}]
