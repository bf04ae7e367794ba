schema: finhil.actuator/1
name: bad
description: a bad actuator profile
kind: emulator
capabilities: {tachometer: maybe}
