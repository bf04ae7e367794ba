# The example PD as an external controller WITH a declared certificate — a claim the PD does NOT keep: 0.013 deg of fin (it reaches ~0.055 deg).
# Same form as design.json's certificate block; the reporter scores it exactly as a derived one and marks it
# "declared, not derived" (docs/controller-contract.md, "Declared certificate").
schema: finhil.controller/1
name: python_pd_declared_broken
description: example PD, declared certificate (broken)
kind: external
uses_tachometer: true
lockstep: {answer_deadline_s: 0.2}
certificate:
  kind: sampled_ellipsoid
  state: [theta_m_err_rad, omega_m_err_radps]   # the true tracking error, motor side
  M: [[1.0, 0.0], [0.0, 0.001]]
  c: 0.0005
  entry_time_s: 0.1
  note: declared by the example's author for the tests (broken)
