# Real-time runs for the run.mcap overhead measurement (tools/mcap-check/overhead.sh): p99 lateness with and
# without run.mcap, and what writing it costs. Three 4 s runs on long-lived nodes: each run's run.mcap is written
# while the nodes wait for the next run, so a cost would show in the following run's lateness.
suite: mcap_overhead
description: Three 4 s real-time sine runs (robust full state)

defaults:
  plant: {card: ../../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.2
  controller: {name: robust_full_state}

scenarios:
  - name: rt_sine_1hz
    duration_s: 4.0
    settle_time_s: 1.0
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 1}
  - name: rt_sine_2hz
    duration_s: 4.0
    settle_time_s: 1.0
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 2}
  - name: rt_sine_05hz
    duration_s: 4.0
    settle_time_s: 1.0
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 0.5}
