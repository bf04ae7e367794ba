# Scenarios of the plugin / external falsify tests (bench/falsify/tests/falsify_plugin_test.cpp,
# bench/falsify/tests/plugin_falsify_test.sh; docs/falsify.md "Controllers the bench did not design").
# A template: the tests replace @SOURCE_DIR@, @PD_PLUGIN@ and @BUILTIN_PLUGIN@ with absolute paths.
suite: falsify_plugin_test
defaults:
  plant: {card: "@SOURCE_DIR@/config/plant/reference_fin.yaml"}
  duration_s: 2.0
  settle_time_s: 1.0
  time_mode: lockstep
  control_period_s: 0.001
  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}

scenarios:
  # The example PD plugin claiming a fin-error bound it does not keep (0.05 deg after 0.5 s; it reaches ~0.1 deg).
  - name: pd_claim_broken
    controller: {name: plugin, params: {library: "@PD_PLUGIN@", wn_hz: 40, declare_fin_bound_deg: 0.05, declare_entry_time_s: 1.0}}
    criteria: {peak_fin_error_deg_max: 0.5}
    search: {d1: box, d2: box, U: box, budget: 6}
  # The same PD claiming a bound it keeps.
  - name: pd_claim_kept
    controller: {name: plugin, params: {library: "@PD_PLUGIN@", wn_hz: 40, declare_fin_bound_deg: 0.3, declare_entry_time_s: 1.0}}
    criteria: {peak_fin_error_deg_max: 0.5}
    search: {d1: box, d2: box, U: box, budget: 6}
  # No declared certificate: only --objective criteria can attack it.
  - name: pd_no_claim
    controller: {name: plugin, params: {library: "@PD_PLUGIN@"}}
    criteria: {peak_fin_error_deg_max: 0.5, rms_fin_error_deg_max: 0.2}
    search: {d1: box, d2: box, U: box, budget: 6}
  # The built-in controllers' plugin (robust full state: its derived certificate exported through the ABI) against
  # the built-in controller itself: the same evaluations, bit for bit.
  - name: builtin_plugin_full_state
    controller: {name: plugin, params: {library: "@BUILTIN_PLUGIN@", controller: robust_full_state}}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search: {d1: box, d2: box, flow: {points: 2, range: box}, budget: 6}
  - name: builtin_full_state
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04, peak_fin_error_deg_max: 0.06}
    search: {d1: box, d2: box, flow: {points: 2, range: box}, budget: 6}
