schema: finhil.actuator/9
name: bad
description: a bad actuator profile
kind: emulator
