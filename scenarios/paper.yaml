# The paper's Section 7 (Figs. 2-4) on finhil's reference fin, plus the full-state robust controller.
# Command 5 sin(2*pi*3t) deg on the MOTOR angle (as the paper states it), 2 s, lockstep, 1 kHz control.
# Every scenario must meet its `expect`; the PID's criteria are loose, the robust controllers' tighter.
# What was adapted to our plant and why: docs/scenarios.md, "The paper suite".
suite: paper
description: Paper Figs. 2-4 (PID, robust output with the paper's C1=0.2, observer G=200 as pole radius) plus robust full state

defaults:
  plant: {card: ../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0            # the paper's plots settle within 1 s; issue 2 scores "after 1 s"
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
  criteria:                     # motor-axis command: 5 deg motor = 0.05 deg fin (gear K1*K2 = 0.01)
    deadline_misses_max: 0
    e2e_errors_max: 0

scenarios:
  - name: paper_pid             # Fig. 2: "a pretty much steady state error"
    description: PID baseline (tuned by the controller's rule to the robust controllers' bandwidth)
    controller: {name: pid}
    criteria:
      rms_fin_error_deg_max: 0.02     # loose: 2 deg RMS at the motor (the command's own RMS is 3.5 deg)
      peak_fin_error_deg_max: 0.05
      saturation_fraction_max: 0.5
    expect: pass

  - name: paper_robust_output   # Fig. 3. The paper picks gamma = 100, C1 = 0.2, C2 = 10 for ITS plant (parameters
    # unpublished). On ours gamma = 100 (V per unit of y = lambda*e + de/dt) drives the amplifier into
    # saturation on 100 % of the ticks (in-process: RMS fin error 0.126 deg, 36x the PID's), so the numbers do
    # not transfer: we keep the paper's C1 = 0.2 and let the design rule choose gamma >= gamma_min and C2
    # (docs/scenarios.md, "The paper suite"). Since the pointwise-gamma design (docs/controllers.md) gamma is
    # (33) evaluated every cycle and C2 comes from the discrete-time / sensor-resolution limits; in-process:
    # RMS 0.0032 deg (PID 0.0035), peak 0.0081, certificate entered at t = 0 and kept, margin 0.76.
    description: Robust output control (no tachometer), the paper's C1 = 0.2, gamma and C2 from the design bound
    controller: {name: robust_output, params: {C1: 0.2}}
    criteria:
      rms_fin_error_deg_max: 0.006    # 0.6 deg RMS at the motor
      peak_fin_error_deg_max: 0.015
      saturation_fraction_max: 0.25
      entered_certificate: true       # the certified region (0.097 deg of fin) is now honest and kept
      margin_min: 0.0
    expect: pass

  - name: paper_robust_observer # Fig. 4: observer gain "G = 200" read as the observer pole radius [rad/s]
    description: Robust control via an observer (no tachometer), Butterworth observer of radius 200 rad/s
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    criteria:
      rms_fin_error_deg_max: 0.006    # 0.6 deg RMS at the motor
      peak_fin_error_deg_max: 0.015
      saturation_fraction_max: 0.25
    expect: pass

  - name: paper_robust_full_state  # Section 4 (not plotted in the paper): the certificate must hold
    description: Robust full-state feedback (uses the tachometer); enters its certified region and stays
    controller: {name: robust_full_state}
    criteria:
      rms_fin_error_deg_max: 0.006    # 0.6 deg RMS at the motor
      peak_fin_error_deg_max: 0.015
      saturation_fraction_max: 0.25
      entered_certificate: true
      margin_min: 0.0
    expect: pass
