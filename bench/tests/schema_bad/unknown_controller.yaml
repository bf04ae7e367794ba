scenarios:
  - name: a
    controller: {name: lqr}
