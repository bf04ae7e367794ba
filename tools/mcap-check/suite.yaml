# Suite of the run.mcap end-to-end test (tools/mcap-check/mcap_e2e.sh): one short lockstep run of the robust
# full-state controller. The real-time variant (time_mode overridden) is the p99-lateness measurement.
suite: mcap_check
description: One 2 s lockstep sine run whose records (run.mcap above all) the independent reader checks

defaults:
  plant: {card: ../../config/plant/reference_fin.yaml}
  time_mode: lockstep
  control_period_s: 0.001

scenarios:
  - name: sine_lockstep
    description: 2 s sine on the fin, lockstep
    duration_s: 2.0
    settle_time_s: 0.5
    controller: {name: robust_full_state}
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 1}
    expect: pass
