# Robustness suite: corners of the uncertainty box, flow-speed steps, a sudden load change, tachometer loss,
# 5 % CAN frame loss, sensor noise, a small Monte Carlo sample of the box, a run outside the certified
# uncertainty set, and a detuned controller the criteria must catch. 23 simulated seconds in total.
# Commands are on the FIN angle here (the command a vehicle sends), so the load torque matters. The time mode
# follows the target (lockstep on the emulator, real time on an actuator profile). On an external actuator (the
# stand-in, config/actuators/standin.yaml) only can_loss_5pct and pid_detuned_caught run: every other scenario
# needs a load rig, injected sensor faults or the true state, and is skipped with the reason.
suite: robustness
description: Uncertainty-box corners, flow steps, load step, sensor and CAN faults, Monte Carlo, outside the box

defaults:
  plant: {card: ../config/plant/reference_fin.yaml}
  duration_s: 1.5
  settle_time_s: 0.5
  control_period_s: 0.001
  controller: {name: robust_full_state}
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 1}
  criteria:
    rms_fin_error_deg_max: 0.6
    peak_fin_error_deg_max: 1.0
    saturation_fraction_max: 0.3
    deadline_misses_max: 0
    e2e_errors_max: 0
  criteria_by_target:
    external:
      deadline_misses_max: 50   # real time on a shared 2-vCPU host: single wake-ups delayed

scenarios:
  - name: box_corners           # 8 runs: every corner of (d1, d2, U)
    description: Worst-case corners of the uncertainty box the controller was designed for
    duration_s: 1.0
    criteria: {entered_certificate: true}
    sweep:
      grid:
        d1: [box_min, box_max]
        d2: [box_min, box_max]
        U: [box_min, box_max]

  - name: flow_steps            # U: 10 -> 20 m/s in 50 ms at 0.4 s, back to 12 m/s at 1.0 s; piecewise command
    description: Flow-speed steps within the box during a fin manoeuvre (observer-based robust control)
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    reference: {kind: piecewise, axis: fin, file: data/maneuver.csv}
    disturbance:
      flow:
        - {t_start_s: 0.0, u_mps: 10}
        - {t_start_s: 0.4, u_mps: 20, ramp_s: 0.05}
        - {t_start_s: 1.0, u_mps: 12, ramp_s: 0.05}

  - name: load_step             # a sudden extra 5 N*m at the fin. Eq. (14) has no such term, so the design covers
    # it through rho_extra >= |c1/b1| * 5 N*m = 0.206 V (0.25 V): the designer who expects load steps says so,
    # and Assumption 2 then holds at the true state (without it: outside certificate once the fin returns to 0).
    description: Sudden load change (extra fin torque) at 0.75 s with the full-state robust controller
    controller: {name: robust_full_state, params: {rho_extra: 0.25}}
    reference: {kind: trapezoid, axis: fin, amplitude_deg: 6, t_start_s: 0.1, ramp_s: 0.2, hold_s: 1.0}
    disturbance:
      load:
        - {t_start_s: 0.75, extra_torque_nm: 5.0}
    criteria: {peak_fin_error_deg_max: 2.0}

  - name: tach_loss_full_state  # the full-state law needs the speed; on a lost tachometer the controller falls
    # back to a filtered angle derivative (its kNoVelocity flag), so the run is expected to still pass
    description: Tachometer lost at 0.75 s under robust full-state feedback - falls back; the fallback law is not the proved one, so outside certificate
    sensor_faults:
      - {kind: tach_loss, t_start_s: 0.75}
    criteria: {entered_certificate: true}
    expect: outside_certificate   # stale tachometer samples: an assumption of the certificate

  - name: tach_loss_observer    # the observer-based law never reads the tachometer: unaffected
    description: Tachometer lost at 0.75 s under observer-based robust control - expected to pass
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    sensor_faults:
      - {kind: tach_loss, t_start_s: 0.75}
    expect: pass

  - name: can_loss_5pct         # 5 % of all frames dropped; lockstep: in virtual time, bit-identical reruns; on an
    # external actuator by the bench's bus decorators on the wall clock (stand-in: RMS 0.063, peak 0.089)
    description: 5 % CAN frame loss on every id (seeded), observer-based robust control
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    duration_s: 1.0
    can_faults:
      - {kind: drop, id: any, probability: 0.05}
    criteria:                   # a lost POT is a stale input of its tick (the E2E counter gap is no error);
      rms_fin_error_deg_max: 0.1  # a lost AMP_CMD holds the previous command (ZOH) for a tick
      peak_fin_error_deg_max: 0.3

  - name: sensor_noise          # potentiometer noise (0.03 deg), tachometer noise and a 0.2 deg noise burst
    description: Sensor noise on both channels plus a potentiometer noise burst
    plant: {overrides: {pot.noise_sigma: 0.0005, tach.noise_sigma: 0.02}}
    sensor_faults:
      - {kind: pot_noise_burst, t_start_s: 0.6, t_end_s: 0.8, sigma_deg: 0.2}
    criteria: {rms_fin_error_deg_max: 0.6, peak_fin_error_deg_max: 2.0}
    expect: outside_certificate   # noise beyond the certificate's declared bound (0)

  - name: monte_carlo_box       # 4 seeded samples of the box, with random pot noise
    description: Monte Carlo sample of the uncertainty box (d1, d2, U) and potentiometer noise
    duration_s: 1.0
    sweep:
      monte_carlo:
        samples: 4
        seed: 2026
        vary:
          d1: box
          d2: box
          U: box
          pot_noise: {uniform: [0.0, 0.0003]}
    expect: outside_certificate   # noise beyond the certificate's declared bound (0)

  - name: outside_box           # d1 three times nominal and U = 25 m/s: outside what rho was designed for
    description: Load beyond the certified uncertainty set - the verdict must be "outside certificate"
    disturbance:
      load: [{d1: 0.2268}]
      flow: [{u_mps: 25}]
    criteria: {entered_certificate: true}
    expect: outside_certificate

  - name: pid_detuned_caught    # a suite must also catch a bad controller: a PID with far too little gain
    description: Deliberately detuned PID (kp = 0.05 V/rad, ki = kd = 0) against the robust criteria - expected to fail
    controller: {name: pid, params: {kp: 0.05, ki: 0, kd: 0}}
    duration_s: 1.0
    expect: fail
