# An external controller that drives the fin into its mechanical end stop (SDK --misbehave drive@T=V): the
# plant emulator does not trust it — reaching an end stop is a safe state of its own (docs/controller-contract.md
# §3), run ERROR "plant safe state: end stop at t=…". The reference card's end stops are switched on here.
suite: external_faults_end_stop
defaults:
  plant:
    card: ../../../config/plant/reference_fin.yaml
    overrides: {extras.end_stops: true}
  controller: {profile: ../../../config/controllers/python_pd.yaml}
  duration_s: 1.0
  settle_time_s: 0.5
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  expect: error
scenarios:
  - name: fault_end_stop
