#!/usr/bin/python3
"""Writes the bad-input corpus (suites/, cards/, actuators/, dds/) and manifest.tsv from the tables below.

Every case is one bad input: a suite, plant card, actuator profile or DDS profile, a command-line flag or an
environment variable. manifest.tsv: case <TAB> kind <TAB> file (relative to this directory, or -) <TAB>
extra arguments (space-separated, or -) <TAB> environment (K=V, or -) <TAB> expected text (a key or flag the
error must name). run_cases.py runs each through every command that reads it. Rerun after editing:
  /usr/bin/python3 tests/bad_inputs/generate.py
"""
import os
import re
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
CARD_REL = "../../../config/plant/reference_fin.yaml"  # from suites/ and cards/ (inside finhil's tree)

HEAD = """suite: bad
defaults:
  plant: {card: %s}
  controller: {name: pid}
  duration_s: 0.5
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
""" % CARD_REL

# (name, body appended to HEAD, expected text) — body "!WHOLE!..." replaces the whole file
SUITES = [
    # syntax and structure
    ("syntax_unclosed_flow", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5\n", "(syntax)"),
    ("syntax_bad_indent", "  - name: a\n   duration_s: 1\n  x\n", "(syntax)"),
    ("syntax_tab", "  - name: a\n\tduration_s: 1\n", "(syntax)"),
    ("syntax_dup_anchor_alias", "  - name: a\n    duration_s: *nope\n", "(syntax)"),
    ("empty_file", "!WHOLE!", "(document)"),
    ("only_comment", "!WHOLE!# nothing\n", "(document)"),
    ("top_is_list", "!WHOLE!- a\n- b\n", "a mapping"),
    ("top_is_scalar", "!WHOLE!hello\n", "a mapping"),
    ("unknown_top_key", "!WHOLE!suite: x\nscenarioz: []\n", "scenarioz"),
    ("no_scenarios", "!WHOLE!suite: x\n", "scenarios"),
    ("scenarios_not_list", "!WHOLE!suite: x\nscenarios: {a: 1}\n", "scenarios"),
    ("scenario_not_map", "  - just a string\n", "scenarios[0]"),
    ("unknown_scenario_key", "  - name: a\n    durashun_s: 1\n", "durashun_s"),
    ("duplicate_key", "  - name: a\n    duration_s: 1\n    duration_s: 2\n", "duration_s"),
    ("missing_name", "  - duration_s: 1\n", "name"),
    ("defaults_not_map", "!WHOLE!suite: x\ndefaults: [1]\nscenarios:\n  - name: a\n", "defaults"),
    # names (defect 1 and 5)
    ("name_dotdot", "  - name: \"..\"\n", "name"),
    ("name_dot", "  - name: \".\"\n", "name"),
    ("name_slash", "  - name: a/b\n", "name"),
    ("name_abs", "  - name: /etc\n", "name"),
    ("name_updir", "  - name: ../../x\n", "name"),
    ("name_inner_dotdot", "  - name: a..b\n", "name"),
    ("name_space", "  - name: a b\n", "name"),
    ("name_newline", "  - name: \"a\\nb\"\n", "name"),
    ("name_300", "  - name: " + "n" * 300 + "\n", "name"),
    ("name_101", "  - name: " + "n" * 101 + "\n", "name"),
    ("name_backslash", "  - name: 'a\\b'\n", "name"),
    ("name_unicode", "  - name: fin\u00e9\n", "name"),
    ("name_empty", "  - name: ''\n", "name"),
    ("name_list", "  - name: [a]\n", "name"),
    ("name_duplicate", "  - name: a\n  - name: a\n", "name"),
    ("suite_dotdot", "!WHOLE!" + HEAD.replace("suite: bad", "suite: \"..\"") + "  - name: a\n", "suite"),
    ("suite_abs", "!WHOLE!" + HEAD.replace("suite: bad", "suite: /tmp/x") + "  - name: a\n", "suite"),
    ("suite_updir", "!WHOLE!" + HEAD.replace("suite: bad", "suite: ../../x") + "  - name: a\n", "suite"),
    ("suite_300", "!WHOLE!" + HEAD.replace("suite: bad", "suite: " + "s" * 300) + "  - name: a\n", "suite"),
    ("suite_ctrl", "!WHOLE!" + HEAD.replace("suite: bad", "suite: \"a\\tb\"") + "  - name: a\n", "suite"),
    # timing (defects 7 and 8)
    ("duration_zero", "  - name: a\n    duration_s: 0\n", "duration_s"),
    ("duration_negative", "  - name: a\n    duration_s: -1\n", "duration_s"),
    ("duration_nan", "  - name: a\n    duration_s: .nan\n", "duration_s"),
    ("duration_inf", "  - name: a\n    duration_s: .inf\n", "duration_s"),
    ("duration_text", "  - name: a\n    duration_s: long\n", "duration_s"),
    ("duration_over_day", "  - name: a\n    duration_s: 86401\n", "duration_s"),
    ("duration_1e300", "  - name: a\n    duration_s: 1e300\n", "duration_s"),
    ("start_delay_1e9", "  - name: a\n    start_delay_s: 1e9\n", "start_delay_s"),
    ("start_delay_negative", "  - name: a\n    start_delay_s: -1\n", "start_delay_s"),
    ("start_delay_601", "  - name: a\n    start_delay_s: 601\n", "start_delay_s"),
    ("watchdog_zero", "  - name: a\n    watchdog_s: 0\n", "watchdog_s"),
    ("watchdog_100", "  - name: a\n    watchdog_s: 100\n", "watchdog_s"),
    ("period_zero", "  - name: a\n    control_period_s: 0\n", "control_period_s"),
    ("period_over_sync", "  - name: a\n    duration_s: 1\n    control_period_s: 0.07\n", "control_period_s"),
    ("period_not_multiple", "  - name: a\n    control_period_s: 0.00101\n", "control_period_s"),
    ("period_gt_duration", "  - name: a\n    duration_s: 0.01\n    control_period_s: 0.05\n", "control_period_s"),
    ("settle_ge_duration", "  - name: a\n    settle_time_s: 0.5\n", "settle_time_s"),
    ("settle_negative", "  - name: a\n    settle_time_s: -0.1\n", "settle_time_s"),
    ("time_mode_bad", "  - name: a\n    time_mode: fast\n", "time_mode"),
    ("seed_negative", "  - name: a\n    seed: -3\n", "seed"),
    ("seed_text", "  - name: a\n    seed: abc\n", "seed"),
    # controller
    ("controller_unknown", "  - name: a\n    controller: {name: pdi}\n", "controller.name"),
    ("controller_not_map", "  - name: a\n    controller: pid\n", "controller"),
    ("controller_unknown_key", "  - name: a\n    controller: {name: pid, gains: 1}\n", "gains"),
    ("controller_param_list", "  - name: a\n    controller: {name: pid, params: {kp: [1]}}\n", "kp"),
    ("controller_params_not_map", "  - name: a\n    controller: {name: pid, params: [1]}\n", "params"),
    ("controller_profile_and_name", "  - name: a\n    controller: {name: pid, profile: x.yaml}\n", "profile"),
    ("controller_profile_missing", "  - name: a\n    controller: {profile: nowhere.yaml}\n", "profile"),
    ("controller_profile_escape", "  - name: a\n    controller: {profile: ../../../../../../etc/hostname}\n", "profile"),
    ("plugin_no_library", "  - name: a\n    controller: {name: plugin}\n", "library"),
    ("plugin_library_escape", "  - name: a\n    controller: {name: plugin, params: {library: /usr/lib/x86_64-linux-gnu/libc.so.6}}\n", "library"),
    ("plugin_library_missing", "  - name: a\n    controller: {name: plugin, params: {library: nope.so}}\n", "library"),
    ("controller_param_null", "  - name: a\n    controller: {name: pid, params: {kp: null}}\n", "kp"),
    # reference
    ("reference_kind_bad", "  - name: a\n    reference: {kind: sinus}\n", "reference.kind"),
    ("reference_not_map", "  - name: a\n    reference: 5\n", "reference"),
    ("reference_unknown_key", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 1, colour: red}\n", "colour"),
    ("reference_amplitude_huge", "  - name: a\n    reference: {kind: sine, axis: fin, amplitude_deg: 90, frequency_hz: 1}\n", "reference"),
    ("reference_freq_zero", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 0}\n", "frequency_hz"),
    ("reference_freq_nyquist", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 600}\n", "frequency_hz"),
    ("reference_axis_bad", "  - name: a\n    reference: {kind: sine, axis: rudder, amplitude_deg: 5, frequency_hz: 1}\n", "axis"),
    ("reference_t_start_outside", "  - name: a\n    reference: {kind: step, amplitude_deg: 5, t_start_s: 9}\n", "t_start_s"),
    ("reference_amplitude_text", "  - name: a\n    reference: {kind: sine, amplitude_deg: big, frequency_hz: 1}\n", "amplitude_deg"),
    ("reference_missing_amp", "  - name: a\n    reference: {kind: sine, frequency_hz: 1}\n", "amplitude_deg"),
    ("csv_escape_passwd", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: ../../../../../../../etc/passwd}\n", "file"),
    ("csv_absolute_outside", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: /etc/hostname}\n", "file"),
    ("csv_device", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: /dev/zero}\n", "file"),
    ("csv_missing", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: none.csv}\n", "file"),
    ("csv_bad_header", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: data/bad_header.csv}\n", "header"),
    ("csv_bad_number", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: data/bad_number.csv}\n", "value"),
    ("csv_directory", "  - name: a\n    reference: {kind: piecewise, axis: fin, file: data}\n", "file"),
    # plant
    ("plant_missing_card", "  - name: a\n    plant: {card: nowhere.yaml}\n", "plant.card"),
    ("plant_card_escape", "  - name: a\n    plant: {card: ../../../../../../etc/hostname}\n", "plant.card"),
    ("plant_card_device", "  - name: a\n    plant: {card: /dev/null}\n", "plant.card"),
    ("plant_not_map", "  - name: a\n    plant: card.yaml\n", "plant"),
    ("plant_unknown_key", "  - name: a\n    plant: {card: %s, colour: red}\n" % CARD_REL, "colour"),
    ("override_unknown", "  - name: a\n    plant: {overrides: {R_cc: 1}}\n", "R_cc"),
    ("override_negative_inertia", "  - name: a\n    plant: {overrides: {I_m: -1}}\n", "I_m"),
    ("override_list", "  - name: a\n    plant: {overrides: {R_c: [1]}}\n", "R_c"),
    ("override_dt_not_multiple", "  - name: a\n    plant: {overrides: {dt: 3.0e-5}}\n", "control_period_s"),
    ("override_adc_bits_24", "  - name: a\n    plant: {overrides: {pot.adc_bits: 24}}\n", "adc_bits"),
    # disturbance and faults
    ("load_not_list", "  - name: a\n    disturbance: {load: 5}\n", "load"),
    ("load_model_bad", "  - name: a\n    disturbance: {load: [{model: eq99}]}\n", "model"),
    ("load_t_start_order", "  - name: a\n    disturbance: {load: [{t_start_s: 0.2, d1: 0.1}, {t_start_s: 0.1, d1: 0.1}]}\n", "t_start_s"),
    ("flow_negative", "  - name: a\n    disturbance: {flow: [{u_mps: -3}]}\n", "u_mps"),
    ("flow_ramp_past_end", "  - name: a\n    disturbance: {flow: [{t_start_s: 0.1, u_mps: 10, ramp_s: 9}]}\n", "ramp_s"),
    ("disturbance_unknown", "  - name: a\n    disturbance: {wind: 3}\n", "wind"),
    ("sensor_fault_kind", "  - name: a\n    sensor_faults: [{kind: gremlin, t_start_s: 0.1}]\n", "kind"),
    ("sensor_fault_outside", "  - name: a\n    sensor_faults: [{kind: tach_loss, t_start_s: 2.5}]\n", "t_start_s"),
    ("sensor_fault_end_before_start", "  - name: a\n    sensor_faults: [{kind: tach_loss, t_start_s: 0.3, t_end_s: 0.2}]\n", "t_end_s"),
    ("sensor_faults_not_list", "  - name: a\n    sensor_faults: {kind: tach_loss}\n", "sensor_faults"),
    ("can_fault_kind", "  - name: a\n    can_faults: [{kind: explode}]\n", "kind"),
    ("can_fault_probability", "  - name: a\n    can_faults: [{kind: drop, probability: 2}]\n", "probability"),
    ("can_fault_delay_1e9", "  - name: a\n    can_faults: [{kind: delay, delay_s: 1e9}]\n", "delay_s"),
    ("can_fault_delay_zero", "  - name: a\n    can_faults: [{kind: delay, delay_s: 0}]\n", "delay_s"),
    ("can_fault_jitter", "  - name: a\n    can_faults: [{kind: delay, delay_s: 0.001, jitter_s: 0.01}]\n", "jitter_s"),
    ("can_fault_id_huge", "  - name: a\n    can_faults: [{kind: drop, probability: 0.1, id: 0xFFFFFFFFF}]\n", "id"),
    ("can_fault_node_256", "  - name: a\n    can_faults: [{kind: drop, probability: 0.1, node: 256}]\n", "node"),
    # criteria and expect
    ("criteria_unknown", "  - name: a\n    criteria: {rms_fin_error_deg_maxx: 1}\n", "criteria"),
    ("criteria_negative", "  - name: a\n    criteria: {rms_fin_error_deg_max: -1}\n", "rms_fin_error_deg_max"),
    ("criteria_not_map", "  - name: a\n    criteria: [1]\n", "criteria"),
    ("expect_bad", "  - name: a\n    expect: maybe\n", "expect"),
    ("requires_bad", "  - name: a\n    requires: [teleport]\n", "requires"),
    ("requires_not_list", "  - name: a\n    requires: tachometer\n", "requires"),
    # sweeps and the run cap (defect 6)
    ("sweep_both", "  - name: a\n    sweep: {grid: {d1: [0.1]}, monte_carlo: {samples: 2, vary: {d1: box}}}\n", "sweep"),
    ("sweep_unknown_key", "  - name: a\n    sweep: {grid: {colour: [1, 2]}}\n", "colour"),
    ("sweep_empty_values", "  - name: a\n    sweep: {grid: {d1: []}}\n", "d1"),
    ("sweep_grid_too_big", "  - name: a\n    sweep: {grid: {d1: [%s], d2: [%s]}}\n" % (",".join(["0.05"] * 101), ",".join(["-0.5"] * 100)), "grid"),
    ("sweep_mc_samples_zero", "  - name: a\n    sweep: {monte_carlo: {samples: 0, vary: {d1: box}}}\n", "samples"),
    ("sweep_mc_samples_huge", "  - name: a\n    sweep: {monte_carlo: {samples: 1000000, vary: {d1: box}}}\n", "samples"),
    ("sweep_mc_lo_gt_hi", "  - name: a\n    sweep: {monte_carlo: {samples: 2, vary: {d1: {uniform: [2, 1]}}}}\n", "uniform"),
    ("sweep_box_bad_key", "  - name: a\n    sweep: {monte_carlo: {samples: 2, vary: {amplitude_deg: box}}}\n", "amplitude_deg"),
    ("total_runs_over_cap", "".join("  - name: s%d\n    sweep: {monte_carlo: {samples: 10000, vary: {U: {uniform: [10, 20]}}}}\n" % i for i in range(11)), "--max-runs"),
    ("sweep_plant_dt", "  - name: a\n    sweep: {grid: {plant.dt: [2.0e-5, 3.0e-5]}}\n", "control_period_s"),
    # buses (defect 9)
    ("can_uri_bogus", "  - name: a\n    can_uri: bogus://x\n", "can_uri"),
    ("can_uri_port_range", "  - name: a\n    can_uri: \"udp://239.74.163.2:99999?iface=127.0.0.1\"\n", "can_uri"),
    ("can_uri_lan_iface", "  - name: a\n    can_uri: \"udp://239.74.163.2:45841?iface=192.168.1.10\"\n", "--allow-network"),
    ("can_uri_ttl", "  - name: a\n    can_uri: \"udp://239.74.163.2:45841?iface=127.0.0.1&ttl=5\"\n", "--allow-network"),
    ("can_uri_number", "  - name: a\n    can_uri: [1]\n", "can_uri"),
    # YAML oddities
    ("nul_in_scalar", "  - name: a\n    description: \"x\\0y\"\n", "NUL"),
    ("alias_bomb", "!WHOLE!" + "".join("a%d: &a%d [%s]\n" % (i, i, ", ".join(["*a%d" % (i - 1)] * 10) if i else ", ".join(["x"] * 10)) for i in range(8)), "aliases expanded"),
    ("deep_nesting", "  - name: a\n    description: " + "[" * 2000 + "]" * 2000 + "\n", "(syntax)"),
    ("include_missing", "!WHOLE!suite: x\ninclude: nowhere.yaml\n", "include"),
    ("include_escape", "!WHOLE!suite: x\ninclude: ../../../../../../etc/hostname\n", "include"),
    ("include_self", "!WHOLE!suite: x\ninclude: include_self.yaml\n", "include"),
    ("include_device", "!WHOLE!suite: x\ninclude: /dev/zero\n", "include"),
]

CARD_TEXT = open(os.path.join(HERE, "..", "..", "config", "plant", "reference_fin.yaml")).read()


def card_edit(pattern, repl):
    text, n = re.subn(pattern, repl, CARD_TEXT, count=1, flags=re.M)
    assert n == 1, pattern
    return text


# (name, card text, expected key)
CARDS = [
    ("card_R_c_negative", card_edit(r"^R_c: .*$", "R_c: -0.3"), "R_c"),
    ("card_R_c_text", card_edit(r"^R_c: .*$", "R_c: high"), "R_c"),
    ("card_L_negative", card_edit(r"^L: .*$", "L: -1"), "L"),
    ("card_K_t_zero", card_edit(r"^K_t: .*$", "K_t: 0"), "K_t"),
    ("card_I_m_nan", card_edit(r"^I_m: .*$", "I_m: .nan"), "I_m"),
    ("card_I_L_inf", card_edit(r"^I_L: .*$", "I_L: .inf"), "I_L"),
    ("card_K1_zero", card_edit(r"^K1: .*$", "K1: 0"), "K1"),
    ("card_dt_zero", card_edit(r"^dt: .*$", "dt: 0"), "dt"),
    ("card_dt_negative", card_edit(r"^dt: .*$", "dt: -2e-5"), "dt"),
    ("card_theta_max_zero", card_edit(r"^theta_L_max: .*$", "theta_L_max: 0"), "theta_L_max"),
    ("card_missing_R_c", card_edit(r"^R_c: .*\n", ""), "R_c"),
    ("card_unknown_key", CARD_TEXT + "\nwarp_factor: 9\n", "warp_factor"),
    ("card_load_model_bad", card_edit(r"^  model: eq14.*$", "  model: eq99"), "model"),
    ("card_box_inverted", card_edit(r"^  d1_min: .*$", "  d1_min: 0.5"), "d1"),
    ("card_pot_bits_zero", card_edit(r"^  adc_bits: 12$", "  adc_bits: 0"), "adc_bits"),
    ("card_pot_rate_zero", card_edit(r"^  rate_hz: 1000.0$", "  rate_hz: 0"), "rate_hz"),
    ("card_pot_range_inverted", card_edit(r"^  range_min: .*$", "  range_min: 1.0"), "range"),
    ("card_not_map", "- a\n- b\n", "map of keys"),
    ("card_syntax", CARD_TEXT + "\n  : : :\n", "card_syntax.yaml:84:3"),
    ("card_empty", "", "plant card"),
    ("card_nul", card_edit(r"^description: .*$", 'description: "a\\0b"'), "description"),
    ("card_U_negative", card_edit(r"^  U: 15.0.*$", "  U: -15"), "U"),
]

PROFILE_HEAD = """schema: finhil.actuator/1
name: bad
description: a bad actuator profile
kind: emulator
"""
# (name, profile text, expected key)
ACTUATORS = [
    ("actuator_schema_bad", PROFILE_HEAD.replace("finhil.actuator/1", "finhil.actuator/9"), "schema"),
    ("actuator_kind_bad", PROFILE_HEAD.replace("kind: emulator", "kind: teleporter"), "kind"),
    ("actuator_unknown_key", PROFILE_HEAD + "colour: red\n", "colour"),
    ("actuator_not_map", "- a\n", "actuator"),
    ("actuator_empty", "", "actuator"),
    ("actuator_syntax", PROFILE_HEAD + "safety: {soft_limit_deg: 3\n", "actuator"),
    ("actuator_soft_limit_negative", PROFILE_HEAD + "safety: {soft_limit_deg: -5}\n", "soft_limit_deg"),
    ("actuator_soft_limit_nan", PROFILE_HEAD + "safety: {soft_limit_deg: .nan}\n", "soft_limit_deg"),
    ("actuator_rate_text", PROFILE_HEAD + "safety: {rate_limit_deg_s: fast}\n", "rate_limit_deg_s"),
    ("actuator_watchdog_huge", PROFILE_HEAD + "watchdog_s: 1e9\n", "watchdog_s"),
    ("actuator_caps_not_map", PROFILE_HEAD + "capabilities: [tachometer]\n", "capabilities"),
    ("actuator_cap_bad_value", PROFILE_HEAD + "capabilities: {tachometer: maybe}\n", "tachometer"),
]

DDS_GOOD = open(os.path.join(HERE, "..", "..", "config", "dds", "localhost.xml")).read()
# (name, profile text, expected text)
DDS = [
    ("dds_not_xml", "this is not xml\n", "--dds-profile"),
    ("dds_empty", "", "--dds-profile"),
    ("dds_truncated", DDS_GOOD[: len(DDS_GOOD) // 2], "--dds-profile"),
    ("dds_no_participant", '<?xml version="1.0"?>\n<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles></profiles></dds>\n', "--dds-profile"),
    ("dds_unset_env", DDS_GOOD.replace("127.0.0.1", "${FINHIL_TEST_SURELY_UNSET_VARIABLE}", 1), "--dds-profile"),
]

# (name, extra arguments, environment, expected text): a valid suite with one bad flag or variable
FLAGS = [
    ("flag_timeout_negative", "--timeout -1", "-", "--timeout"),
    ("flag_timeout_nan", "--timeout nan", "-", "--timeout"),
    ("flag_timeout_inf", "--timeout inf", "-", "--timeout"),
    ("flag_timeout_huge", "--timeout 1e12", "-", "--timeout"),
    ("flag_startup_zero", "--startup-timeout 0", "-", "--startup-timeout"),
    ("flag_startup_negative", "--startup-timeout -5", "-", "--startup-timeout"),
    ("flag_can_port_70000", "--can-port 70000", "-", "--can-port"),
    ("flag_can_port_zero", "--can-port 0", "-", "--can-port"),
    ("flag_can_port_text", "--can-port abc", "-", "--can-port"),
    ("flag_jobs_zero", "-j 0", "-", "-j"),
    ("flag_domain_huge", "--domain 500", "-", "domain"),
    ("flag_format_bad", "--format pdf", "-", "pdf"),
    ("flag_progress_bad", "--progress loud", "-", "--progress"),
    ("flag_shard_bad", "--shard 3/2", "-", "--shard"),
    ("flag_max_runs_text", "--max-runs lots", "-", "--max-runs"),
    ("flag_unknown", "--turbo", "-", "--turbo"),
    ("flag_controller_profile_missing", "--controller-profile /nonexistent/x.yaml", "-", "--controller-profile"),
    ("flag_actuator_missing", "--actuator /nonexistent/a.yaml", "-", "--actuator"),
    ("flag_dds_profile_missing", "--dds-profile /nonexistent/p.xml", "-", "--dds-profile"),
    ("flag_actuator_device", "--actuator /dev/zero", "-", "--actuator"),
    ("flag_dds_profile_device", "--dds-profile /dev/zero", "-", "--dds-profile"),
    ("flag_controller_profile_device", "--controller-profile /dev/null", "-", "--controller-profile"),
    ("env_domain_text", "-", "FINHIL_DDS_DOMAIN=abc", "FINHIL_DDS_DOMAIN"),
    ("env_domain_huge", "-", "FINHIL_DDS_DOMAIN=999", "FINHIL_DDS_DOMAIN"),
    ("env_profile_missing", "-", "FINHIL_DDS_PROFILE=/nonexistent/p.xml", "p.xml"),
    ("env_ci_node_bad", "-", "CI_NODE_INDEX=x CI_NODE_TOTAL=2", "CI_NODE_INDEX"),
    ("env_slurm_outside", "-", "SLURM_ARRAY_TASK_ID=9 SLURM_ARRAY_TASK_COUNT=2", "SLURM_ARRAY_TASK_ID"),
]

GOOD_SUITE = HEAD.replace("suite: bad", "suite: good") + "  - name: ok\n"


def main():
    for sub in ("suites", "cards", "actuators", "dds"):
        shutil.rmtree(os.path.join(HERE, sub), ignore_errors=True)
        os.makedirs(os.path.join(HERE, sub))
    os.makedirs(os.path.join(HERE, "suites", "data"))
    with open(os.path.join(HERE, "suites", "data", "bad_header.csv"), "w") as f:
        f.write("time,angle\n0,0\n")
    with open(os.path.join(HERE, "suites", "data", "bad_number.csv"), "w") as f:
        f.write("t_s,value_deg\n0,0\n0.1,abc\n")
    with open(os.path.join(HERE, "suites", "good.yaml"), "w") as f:
        f.write(GOOD_SUITE)
    rows = []
    names = set()
    for name, body, want in SUITES:
        assert name not in names, name
        names.add(name)
        text = body[len("!WHOLE!"):] if body.startswith("!WHOLE!") else HEAD + body
        with open(os.path.join(HERE, "suites", name + ".yaml"), "w") as f:
            f.write(text)
        rows.append((name, "suite", "suites/%s.yaml" % name, "-", "-", want))
    for name, text, want in CARDS:
        with open(os.path.join(HERE, "cards", name + ".yaml"), "w") as f:
            f.write(text)
        # the card through a suite that names it (scenario check, bench run) and `finhil design`
        with open(os.path.join(HERE, "cards", name + ".suite.yaml"), "w") as f:
            f.write(HEAD.replace(CARD_REL, name + ".yaml") + "  - name: a\n")
        rows.append((name, "card", "cards/%s.yaml" % name, "-", "-", want))
    for name, text, want in ACTUATORS:
        with open(os.path.join(HERE, "actuators", name + ".yaml"), "w") as f:
            f.write(text)
        rows.append((name, "actuator", "actuators/%s.yaml" % name, "-", "-", want))
    for name, text, want in DDS:
        with open(os.path.join(HERE, "dds", name + ".xml"), "w") as f:
            f.write(text)
        rows.append((name, "dds", "dds/%s.xml" % name, "-", "-", want))
    for name, args, env, want in FLAGS:
        rows.append((name, "flag", "-", args, env, want))
    with open(os.path.join(HERE, "manifest.tsv"), "w") as f:
        f.write("# case\tkind\tfile\targs\tenv\texpected (generated by generate.py)\n")
        for r in rows:
            f.write("\t".join(r) + "\n")
    print("%d cases" % len(rows))


if __name__ == "__main__":
    main()
