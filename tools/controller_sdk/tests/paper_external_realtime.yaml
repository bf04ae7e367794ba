# The paper scenario in REAL TIME against the external Python PD (it runs on its own 1 kHz clock; no SYNC).
# Criteria of the paper's PID baseline (the loosest of the suite): a Python process on a shared 2-core VM
# answers with a wall-clock latency of up to ~1 ms, and the nodes miss deadlines (no deadline criterion here).
suite: paper_external_rt
description: scenarios/paper.yaml's first scenario in real time with the external Python PD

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
