suite: x
include: /dev/zero
