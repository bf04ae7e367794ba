schema: finhil.actuator/1
name: bad
description: a bad actuator profile
kind: emulator
safety: {soft_limit_deg: -5}
