# Certificates that can fail (docs/certificate.md). Every robust design here is scored against the sampled-data
# invariant ellipse its own design proved; `certified_bound_deg_max` is the requirement a design must prove,
# like a spec line. The paper reference on the fin axis (5 deg, 3 Hz), lockstep, 1 kHz control.
# Bounds proved by `finhil design --plant config/plant/reference_fin.yaml --controller robust_full_state
# --ref-axis fin [--param ...]`: default 0.195 deg of fin, K halved 0.333 deg, epsilon x100 0.817 deg;
# epsilon / 10 makes the 1 kHz boundary-layer loop unstable (spectral radius 8.1) and is refused.
# The requirement is 0.2 deg of fin.
suite: certificate
description: Sampled-data certificates that can fail - default designs pass, detuned designs and the PID fail, unstable designs are refused

defaults:
  plant: {card: ../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria:
    certified_bound_deg_max: 0.2
    entered_certificate: true
    margin_min: 0.0
    deadline_misses_max: 0
    e2e_errors_max: 0

scenarios:
  - name: full_state_default
    description: Default robust full-state design - proves 0.195 deg and keeps it
    controller: {name: robust_full_state}
    expect: pass

  - name: full_state_k_halved
    description: K halved (k1, k2 / 2) - the design proves only 0.333 deg, beyond the requirement
    controller: {name: robust_full_state, params: {k1: 0.779769971, k2: 0.0041052662805}}
    expect: fail

  - name: full_state_eps_x100
    description: Boundary layer epsilon x100 - the design proves only 0.817 deg, beyond the requirement
    controller: {name: robust_full_state, params: {epsilon: 209481}}
    expect: fail

  - name: pid_against_certificate
    description: The PID has no certificate, so it cannot meet a certified-bound requirement
    controller: {name: pid}
    criteria: {entered_certificate: null, margin_min: null}
    expect: fail

  - name: full_state_eps_div10
    description: Boundary layer epsilon / 10 - the sampled loop is unstable; the design is refused (run ERROR)
    controller: {name: robust_full_state, params: {epsilon: 209.481}}
    expect: error
