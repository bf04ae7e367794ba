# Scenarios of the falsify tests (bench/falsify/tests/falsify_test.cpp) and tools/falsify-table.sh.
suite: falsify_test
defaults:
  plant: {card: ../../../../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  # The PID (a linear law) against its own peak criterion over the box: the load is a stiffness d1 q U^2 (plus a
  # cubic term), the worst case is a corner of d1 x d2 x U (the test checks it against an interior grid).
  - name: pid_box
    controller: {name: pid}
    criteria: {peak_fin_error_deg_max: 0.12}
    search: {d1: box, d2: box, U: box, budget: 8}

  # The default full-state design, certificate margin, box + a 4-point U(t) (the issue's table).
  - name: full_state_box_flow
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search:
      d1: box
      d2: box
      flow: {points: 4, range: box}

  # Output and observer designs (bound / worst-peak ratio per robust controller).
  - name: output_box_flow
    controller: {name: robust_output, params: {C1: 0.2}}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.085}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}
  - name: observer_box_flow
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}

  # Seeded faulty controllers: K halved against the 0.2 deg certified-bound requirement; the PID against the
  # robust controllers' RMS criterion.
  - name: k_halved_bound
    controller: {name: robust_full_state, params: {k1: 0.779769971, k2: 0.0041052662805}}
    criteria: {certified_bound_deg_max: 0.2}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}
  - name: pid_vs_robust_rms
    controller: {name: pid}
    criteria: {rms_fin_error_deg_max: 0.04}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}

  # Load steps and noise (outside the certificate's assumptions: count for the criteria only).
  - name: full_state_steps_noise
    controller: {name: robust_full_state}
    criteria: {peak_fin_error_deg_max: 0.06}
    search:
      U: box
      load_steps: {count: 1, amplitude_nm: [-2, 2], time_s: [1.0, 1.5]}
      noise: {pot_sigma_max: 0.0005}

  # The same search on the fast plant step (exponential integrator, 100 us: 6.6e-12 rad from RK4 at 10 us on the
  # paper scenario, tools/falsify-table.sh) — the speed row of the table.
  - name: full_state_box_flow_exp100
    plant: {card: ../../../../config/plant/reference_fin.yaml, overrides: {integrator: exponential, dt: 1.0e-4}}
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}

  # The step of the speed benchmark: exponential integrator at 250 us (just below the card's dt <= L/R_c = 274 us;
  # 3.0e-10 rad from RK4 at 10 us on the paper scenario, tools/falsify-table.sh section 5).
  - name: full_state_box_flow_exp250
    plant: {card: ../../../../config/plant/reference_fin.yaml, overrides: {integrator: exponential, dt: 2.5e-4}}
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}

  # The motor-axis reference (the paper's 5 deg sine on the motor angle), where every robust design has a
  # sampled-data certificate: the bound / worst-peak ratio of all three (tools/falsify-table.sh section 3).
  - name: full_state_motor_box_flow
    controller: {name: robust_full_state}
    reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
    plant: {overrides: {integrator: exponential, dt: 2.5e-4}}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}
  - name: output_motor_box_flow
    controller: {name: robust_output}
    reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
    plant: {overrides: {integrator: exponential, dt: 2.5e-4}}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}
  - name: observer_motor_box_flow
    controller: {name: robust_observer}
    reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
    plant: {overrides: {integrator: exponential, dt: 2.5e-4}}
    search: {d1: box, d2: box, flow: {points: 4, range: box}}
