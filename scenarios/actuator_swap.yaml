# Actuator-swap suite (docs/actuator-contract.md): the same file runs against the plant emulator
# (`finhil bench run scenarios/actuator_swap.yaml`) and against a real or stand-in actuator
# (`--actuator standin` / `--actuator external-socketcan`), with only the actuator profile changed.
# Real time only (lockstep is emulator-only); small motions well inside the 28 deg soft limits.
suite: actuator_swap
description: Real-time tracking runs for emulator <-> real actuator comparison; a commanded-load run needs a load rig

defaults:
  plant: {card: ../config/plant/reference_fin.yaml}
  time_mode: realtime
  control_period_s: 0.001
  start_delay_s: 0.3
  duration_s: 1.5
  settle_time_s: 0.5
  controller: {name: robust_full_state}
  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}
  criteria:
    rms_fin_error_deg_max: 1.5
    peak_fin_error_deg_max: 3.0
    margin_min: null            # the certificate margin needs no truth, but the stand-in's plant differs
    deadline_misses_max: 1000   # real time on a shared machine
    e2e_errors_max: 1000

scenarios:
  - name: sine_full_state
    description: 4 deg / 1 Hz sine on the fin, robust full-state feedback (needs the tachometer)

  - name: sine_observer
    description: 4 deg / 1 Hz sine on the fin, observer-based robust control (pot only)
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}

  - name: load_step_needs_rig
    description: extra 2 N*m at the fin at 0.75 s - needs a load rig, skipped on an actuator without one
    disturbance:
      load:
        - {t_start_s: 0.75, extra_torque_nm: 2.0}
