# Both reference paths of a built-in controller: the plan's reference definition (default) and the autopilot's
# FIN_CMD frame read from the bus like an ECU (param reference_source: fin_cmd). Same plant, same seed: the runs
# differ only by FIN_CMD's quantisation (2.5e-5 rad angle, 5e-4 rad/s rate, differenced acceleration) —
# finhil_external_fin_cmd bounds the difference (docs/can-contract.md, FIN_CMD).
suite: fin_cmd_paths
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  seed: 7
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12}
scenarios:
  - name: full_state_plan
    controller: {name: robust_full_state}
  - name: full_state_fin_cmd
    controller: {name: robust_full_state, params: {reference_source: fin_cmd}}
  - name: pid_plan
    controller: {name: pid}
  - name: pid_fin_cmd
    controller: {name: pid, params: {reference_source: fin_cmd}}
