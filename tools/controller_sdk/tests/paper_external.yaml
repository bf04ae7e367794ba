# The paper suite (scenarios/paper.yaml: same plant, reference, duration, lockstep, thresholds) run against an
# EXTERNAL controller: the Python SDK's example PD (config/controllers/python_pd.yaml), which declares no
# certificate — so the full-state scenario's certificate criteria (entered_certificate, certified_bound_deg_max,
# margin_min) are left out here; with them the bench refuses the suite at check time (test
# finhil_external_lockstep checks that refusal on scenarios/paper.yaml itself).
suite: paper_external
description: scenarios/paper.yaml with the controller under test on the bus (Python SDK PD, kind external)

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  controller: {profile: ../../../config/controllers/python_pd.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria:
    deadline_misses_max: 0
    e2e_errors_max: 0

scenarios:
  - name: paper_pid
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, saturation_fraction_max: 0.5}
  - name: paper_robust_output
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.085, saturation_fraction_max: 0.25}
  - name: paper_robust_observer
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06, saturation_fraction_max: 0.25}
  - name: paper_robust_full_state
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06, saturation_fraction_max: 0.25}
