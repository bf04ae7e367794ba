# The paper's Section 7 (Figs. 2-4) on finhil's reference fin, plus the full-state robust controller.
# Command 5 sin(2*pi*3t) deg on the FIN angle (the command a vehicle sends), 2 s, 1 kHz control. The time mode
# follows the target: lockstep on the emulator, real time on an actuator profile (`--actuator`).
# On the motor axis (as the paper states it: 5 deg motor = 0.05 deg fin, ~3 LSB of the 12-bit fin
# potentiometer) every controller is quantisation-bound and the PID is only ~8 % worse; that comparison stays
# available in-process: `finhil loop paper`. Every scenario must meet its `expect`; the PID's criteria are
# loose, the robust controllers' tighter than the PID's measured error (so a PID-level controller fails them).
# `criteria:` are the emulator's (lockstep, scored on the true state); `criteria_by_target.external` is what an
# external actuator must meet instead (real time, scored on its measured POT frames, its own physics): measured on
# the stand-in actuator (config/actuators/standin.yaml), 15 suite runs; why they differ: docs/scenarios.md.
# Thresholds from two bench runs (real processes, DDS, udp CAN, lockstep; identical both times), RMS/peak fin
# error after 1 s: PID 0.0667/0.0986 deg, robust output 0.0308/0.0645, observer 0.0316/0.0427, full state
# 0.0317/0.0413; no saturation. What was adapted to our plant and why: docs/scenarios.md, "The paper suite".
suite: paper
description: Paper Figs. 2-4 (PID, robust output with the paper's C1=0.2, observer G=200 as pole radius) plus robust full state

defaults:
  plant: {card: ../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0            # the paper's plots settle within 1 s; the suites score "after 1 s"
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria:
    deadline_misses_max: 0
    e2e_errors_max: 0
  criteria_by_target:
    external:
      deadline_misses_max: 50   # real time on a shared 2-vCPU host: single wake-ups delayed (2.5 % of 2000 ticks)

scenarios:
  - name: paper_pid             # Fig. 2: "a pretty much steady state error"
    description: PID baseline (tuned by the controller's rule to the robust controllers' bandwidth)
    controller: {name: pid}
    criteria:
      rms_fin_error_deg_max: 0.08     # loose: measured 0.0667 (2x the robust controllers'); command RMS 3.5 deg
      peak_fin_error_deg_max: 0.12    # measured 0.0986
      saturation_fraction_max: 0.5    # measured 0
    criteria_by_target:
      external:                       # stand-in: RMS 0.0649-0.0698, peak 0.105-0.111 (0.53 after a 12-tick host stall)
        peak_fin_error_deg_max: 0.2
    expect: pass

  - name: paper_robust_output   # Fig. 3. The paper picks gamma = 100, C1 = 0.2, C2 = 10 for ITS plant (parameters
    # unpublished). On ours gamma = 100 (V per unit of y = lambda*e + de/dt) drives the amplifier into
    # saturation on 100 % of the ticks, so the numbers do not transfer: we keep the paper's C1 = 0.2 and let
    # the design rule choose gamma >= gamma_min and C2 (docs/scenarios.md, "The paper suite").
    # Bench: RMS 0.0308 deg, peak 0.0645, certified region 1.03 deg of fin entered at t = 0.002 s and kept,
    # margin 0.57.
    description: Robust output control (no tachometer), the paper's C1 = 0.2, gamma and C2 from the design bound
    controller: {name: robust_output, params: {C1: 0.2}}
    criteria:
      rms_fin_error_deg_max: 0.04     # measured 0.0308; below the PID's 0.0667
      peak_fin_error_deg_max: 0.085   # measured 0.0645; below the PID's 0.0986
      saturation_fraction_max: 0.25   # measured 0  (no sampled-data certificate: docs/certificate.md)
    criteria_by_target:
      external:                       # stand-in: RMS 0.0361-0.0389, peak 0.068-0.106; FAIL (RMS 0.085, a +-10 V
        # limit cycle) when the controller acts one period late (docs/scenarios.md)
        rms_fin_error_deg_max: 0.05   # below the PID's 0.065 on the stand-in
        peak_fin_error_deg_max: 0.15
    expect: pass

  - name: paper_robust_observer # Fig. 4: observer gain "G = 200" read as the observer pole radius [rad/s]
    # Bench: RMS 0.0316 deg, peak 0.0427, observer error RMS 0.163 deg (motor), margin 0.998.
    description: Robust control via an observer (no tachometer), Butterworth observer of radius 200 rad/s
    controller: {name: robust_observer, params: {observer_placement: butterworth, observer_radius: 200}}
    criteria:
      rms_fin_error_deg_max: 0.04     # measured 0.0316; below the PID's 0.0667
      peak_fin_error_deg_max: 0.06    # measured 0.0427
      saturation_fraction_max: 0.25   # measured 0
      observer_rms_error_deg_max: 0.25  # motor deg; measured 0.163
      # no sampled-data certificate for the observer loop yet (docs/certificate.md): no certificate criteria
    criteria_by_target:
      external:                       # stand-in: RMS 0.0438-0.0587, peak 0.087-0.248
        rms_fin_error_deg_max: 0.064  # below the PID's 0.065 on the stand-in
        peak_fin_error_deg_max: 0.25
        observer_rms_error_deg_max: null  # needs the true motor angle: an external actuator has none
    expect: pass

  - name: paper_robust_full_state  # Section 4 (not plotted in the paper): the certificate must hold
    # Sampled-data certificate: 0.195 deg of fin (docs/certificate.md), entered at t = 0.
    description: Robust full-state feedback (uses the tachometer); enters its certified region and stays
    controller: {name: robust_full_state}
    criteria:
      rms_fin_error_deg_max: 0.04     # measured 0.0317; below the PID's 0.0667
      peak_fin_error_deg_max: 0.06    # measured 0.0413
      saturation_fraction_max: 0.25   # measured 0
      entered_certificate: true
      certified_bound_deg_max: 0.2   # the design proves 0.195 deg
      margin_min: 0.0
    criteria_by_target:
      external:                       # stand-in: RMS 0.0376-0.0466, peak 0.070-0.161, margin 0.56 (measured state)
        rms_fin_error_deg_max: 0.05   # below the PID's 0.065 on the stand-in
        peak_fin_error_deg_max: 0.15
    expect: pass
