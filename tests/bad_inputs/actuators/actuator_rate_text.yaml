schema: finhil.actuator/1
name: bad
description: a bad actuator profile
kind: emulator
safety: {rate_limit_deg_s: fast}
