suite: x
include: include_self.yaml
