suite: x
include: nowhere.yaml
