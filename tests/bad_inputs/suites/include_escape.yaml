suite: x
include: ../../../../../../etc/hostname
