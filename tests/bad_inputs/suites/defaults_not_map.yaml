suite: x
defaults: [1]
scenarios:
  - name: a
