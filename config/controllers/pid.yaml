# A built-in controller as a profile: what `controller: {name: pid}` does (docs/controller-contract.md §Profiles).
schema: finhil.controller/1
name: pid
description: finhil's PID baseline (built in; tuned by the controller's own rule)
kind: builtin
controller: pid
