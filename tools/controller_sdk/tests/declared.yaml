# Certificate criteria against an external controller's DECLARED certificate (the profile's certificate block):
# a claim it keeps passes, a claim it does not keep fails — the reporter scores both as it scores derived ones.
suite: external_declared
defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12, entered_certificate: true, margin_min: 0.0}
scenarios:
  - name: declared_kept
    controller: {profile: python_pd_declared_kept.yaml}
    expect: pass
  - name: declared_broken
    controller: {profile: python_pd_declared_broken.yaml}
    expect: fail
