# `finhil bench falsify` on an EXTERNAL controller (docs/falsify.md "Controllers the bench did not
# design"): the Python SDK's example PD (tools/controller_sdk/examples/pd.py) on the bus, its profile declaring a
# certificate it does not keep (0.013 deg of fin; it reaches ~0.055 deg). Every evaluation is a bench run, so the
# budget is small. Test: bench/falsify/tests/plugin_falsify_test.sh external (inside tools/netns/confine.sh).
suite: falsify_external_test
defaults:
  plant: {card: ../../../../config/plant/reference_fin.yaml}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}
scenarios:
  - name: sdk_pd_declared_broken
    controller: {profile: ../../../../tools/controller_sdk/tests/python_pd_declared_broken.yaml}
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12}
    search: {d1: box, U: box, budget: 4}
  - name: sdk_pd_declared_kept
    controller: {profile: ../../../../tools/controller_sdk/tests/python_pd_declared_kept.yaml}
    criteria: {rms_fin_error_deg_max: 0.08, peak_fin_error_deg_max: 0.12}
    search: {d1: box, U: box, budget: 4}
