# Misbehaving external controllers (tools/controller_sdk --misbehave), lockstep: the run must be an ERROR (or
# aborted by the pre-run checks) with the documented reason (docs/controller-contract.md, "What the bench
# checks"). expect: error.
suite: external_faults_lockstep
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  controller: {profile: ../../../config/controllers/python_pd.yaml}
  duration_s: 1.0
  settle_time_s: 0.5
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  expect: error
scenarios:
  - name: fault_lockstep
