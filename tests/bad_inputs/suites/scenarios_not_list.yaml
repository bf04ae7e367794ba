suite: x
scenarios: {a: 1}
