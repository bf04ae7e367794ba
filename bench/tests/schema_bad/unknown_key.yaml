scenarios:
  - name: a
    duraton_s: 2
