# The paper scenario (5 sin(2*pi*3t) deg on the fin, 2 s, lockstep, 1 kHz) with the PD plugin example.
# Build the plugin first (docs/controller-plugins.md):
#   cmake --install build --prefix /tmp/finhil-sdk
#   cmake -S examples/controllers/pd_plugin -B build-pd -DCMAKE_PREFIX_PATH=/tmp/finhil-sdk && cmake --build build-pd
#   finhil bench run examples/controllers/pd_plugin/paper_pd.yaml --out out/pd
# Paths are relative to this file. Bench (lockstep, identical on repeat): wn_hz 40 gives RMS 0.068 deg and peak
# 0.099 deg of fin error after 1 s; the declared bound of 0.15 deg after 0.5 s holds (PASS), a claim of
# 0.05 deg does not (FAIL: the error leaves the declared set).
suite: paper_pd_plugin
description: The paper scenario with a user's PD controller loaded as a plugin, its declared certificate scored

defaults:
  plant: {card: ../../../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
  criteria:
    deadline_misses_max: 0
    e2e_errors_max: 0

scenarios:
  - name: pd_plugin_keeps_claim
    description: PD (wn 40 Hz) claims |fin error| <= 0.15 deg after 0.5 s, and keeps it
    controller:
      name: plugin
      params: {library: ../../../build-pd/libpd_plugin.so, wn_hz: 40, declare_fin_bound_deg: 0.15, declare_entry_time_s: 0.5}
    criteria:
      rms_fin_error_deg_max: 0.1      # measured 0.068
      peak_fin_error_deg_max: 0.15    # measured 0.099
      saturation_fraction_max: 0.0
    expect: pass

  - name: pd_plugin_breaks_claim
    description: the same PD claims 0.05 deg and reaches 0.1 deg; the declared certificate FAILs the run
    controller:
      name: plugin
      params: {library: ../../../build-pd/libpd_plugin.so, wn_hz: 40, declare_fin_bound_deg: 0.05, declare_entry_time_s: 0.5}
    criteria:
      rms_fin_error_deg_max: 0.1
    expect: fail
