# The paper suite (scenarios/paper.yaml: same plant, reference, duration, its four scenarios) in REAL TIME against
# the external Python PD (config/controllers/python_pd.yaml): it runs on its own 1 kHz clock, no SYNC. As in
# paper_external.yaml (lockstep), the full-state scenario's certificate criteria are left out: the PD declares no
# certificate, and the bench refuses certificate criteria for it at check time. Every scenario uses the paper's
# PID-baseline thresholds (the loosest of the suite): in lockstep the PD meets the robust controllers' 0.04 deg
# RMS (0.037 deg), in real time it does not (0.042-0.046 deg measured): a Python process on a shared 2-core VM
# answers with a wall-clock latency of up to ~1 ms that its one-period prediction covers only on average, and a
# stiffer PD (omega_n 350-400 rad/s) trips the plant's over-current interlock in real time. No deadline or E2E
# criterion: the nodes miss deadlines without SCHED_FIFO (bus-telemetry completeness is checked by
# external_test.sh).
suite: paper_external_rt
description: scenarios/paper.yaml's four scenarios in real time with the external Python PD

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  controller: {profile: ../../../config/controllers/python_pd.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: realtime
  start_delay_s: 0.3
  control_period_s: 0.001
  watchdog_s: 0.05
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  - name: paper_pid_rt
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, saturation_fraction_max: 0.5}
  - name: paper_robust_output_rt
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, saturation_fraction_max: 0.5}
  - name: paper_robust_observer_rt
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, saturation_fraction_max: 0.5}
  - name: paper_robust_full_state_rt
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, saturation_fraction_max: 0.5}
