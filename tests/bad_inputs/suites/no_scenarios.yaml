suite: x
