// finhil::bench — actuator profiles: load, validate, negotiate (see actuator_profile.hpp).
#include "finhil/bench/actuator_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "finhil/hil_io/bus_uri.hpp"
#include "finhil/plant/plant_card.hpp"
#include "yaml_checker.hpp"

namespace finhil::bench {

namespace {
namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kRpmToRadps = 2.0 * std::numbers::pi / 60.0;
constexpr double kPotWireMax = 1.6384;  // Pot_Angle wire range [rad]

std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

using Checker = detail::YamlChecker<ProfileError>;

/// An integer key in [lo, hi]; false when absent or bad (reported).
bool integer(Checker& C, const YAML::Node& n, const std::string& key, double lo, double hi, std::uint32_t& out) {
  double v = 0.0;
  if (!C.number(n, key, v, lo, hi)) return false;
  if (v != std::floor(v)) {
    C.error(n, key, n.Scalar(), "an integer");
    return false;
  }
  out = static_cast<std::uint32_t>(v);
  return true;
}

std::string stem_of(const std::string& origin) {
  const fs::path p(origin);
  return p.has_stem() ? p.stem().string() : origin;
}

/// The run's plant card with its overrides applied. Throws what finhil::plant throws.
plant::PlantParams run_card(const RunSpec& run) {
  plant::PlantParams card = plant::parse_plant_card(
      run.plan.plant_card_yaml, run.plant_card_path.empty() ? run.plan.run_id : run.plant_card_path);
  std::map<std::string, std::string> ov;
  for (const auto& kv : run.plan.plant_overrides) ov[kv.key] = kv.value;
  if (!ov.empty()) plant::apply_overrides(card, ov, run.plan.run_id);
  return card;
}

}  // namespace

const char* to_string(ActuatorKind k) noexcept { return k == ActuatorKind::kEmulator ? "emulator" : "external"; }

const char* to_string(Decision d) noexcept {
  switch (d) {
    case Decision::kRun: return "run";
    case Decision::kSkip: return "skip";
    case Decision::kError: return "error";
  }
  return "unknown";
}

ActuatorProfile default_emulator_profile() {
  ActuatorProfile p;
  p.name = "emulator";
  p.description = "finhil-plant (the plant emulator) on the run's bus; sensors from the plant card";
  p.kind = ActuatorKind::kEmulator;
  p.from_card = true;
  p.tachometer = true;
  p.load_rig = true;
  p.load_rig_topic = "finhil/load_command";
  p.lockstep = p.sensor_faults = p.ground_truth = true;
  p.u_c_max_V = 0.0;
  p.watchdog_s = 0.02;
  return p;
}

namespace {

/// kind, name, description, bus, node_id, sensors (card | declared).
ActuatorProfile parse_identity(Checker& C, const YAML::Node& root, const std::string& origin) {
  ActuatorProfile p;
  std::string schema;
  if (C.text(root["schema"], "schema", schema) && schema != "finhil.actuator/1")
    C.error(root["schema"], "schema", schema, "finhil.actuator/1");

  std::string kind;
  if (!C.text(root["kind"], "kind", kind)) {
    C.error(root, "kind", "", "emulator or external (required)");
  } else if (kind == "emulator") {
    p = default_emulator_profile();
  } else if (kind == "external") {
    p.kind = ActuatorKind::kExternal;
    p.from_card = false;
    p.tachometer = true;
    p.load_rig = p.lockstep = p.sensor_faults = p.ground_truth = false;
  } else {
    C.error(root["kind"], "kind", kind, "emulator or external");
  }
  p.name = stem_of(origin);
  (void)C.text(root["name"], "name", p.name);
  (void)C.text(root["description"], "description", p.description);

  // bus
  std::string bus;
  const bool have_bus = C.text(root["bus"], "bus", bus);
  if (p.kind == ActuatorKind::kExternal) {
    if (!have_bus) {
      C.error(root, "bus", "", "the CAN URI the actuator is on (socketcan:IFACE or udp://GROUP:PORT?iface=ADDR)");
    } else {
      try {
        const hil_io::BusUri u = hil_io::parse_bus_uri(bus);
        if (u.kind == hil_io::BusKind::kInproc)
          C.error(root["bus"], "bus", bus, "socketcan:IFACE or udp://… (an inproc bus cannot reach another process)");
        p.bus = bus;
      } catch (const std::exception& e) {
        C.error(root["bus"], "bus", bus, std::string("a known CAN bus URI (") + e.what() + ")");
      }
    }
  } else if (have_bus && bus != "slot") {
    C.error(root["bus"], "bus", bus, "'slot' (the emulator runs on the bench's per-slot bus)");
  }

  double node = 1.0;
  if (C.number(root["node_id"], "node_id", node, 1, 127) && node != 1.0)
    C.error(root["node_id"], "node_id", root["node_id"].Scalar(),
            "1 (the contract fixes the actuator's CANopen node id: ids 0x101/0x181/0x281/0x381/0x701)");
  p.node_id = 1;

  // sensors: card (emulator) or declared
  std::string sensors = p.kind == ActuatorKind::kEmulator ? "card" : "declared";
  if (C.text(root["sensors"], "sensors", sensors)) {
    if (sensors != "card" && sensors != "declared") C.error(root["sensors"], "sensors", sensors, "card or declared");
    if (sensors == "card" && p.kind == ActuatorKind::kExternal)
      C.error(root["sensors"], "sensors", sensors, "declared (only the emulator's sensors come from the plant card)");
  }
  p.from_card = sensors == "card";

  return p;
}

/// capabilities.* and load_rig.topic.
void parse_capabilities(Checker& C, const YAML::Node& root, ActuatorProfile& p) {
  const YAML::Node caps = root["capabilities"];
  if (C.map(caps, "capabilities")) {
    C.keys(caps, "capabilities", {"tachometer", "load_rig", "lockstep", "sensor_faults", "ground_truth"});
    if (caps["tachometer"].IsDefined() && p.from_card)
      C.error(caps["tachometer"], "capabilities.tachometer", caps["tachometer"].Scalar(),
              "no entry (with `sensors: card` the plant card's tach.present decides)");
    (void)C.boolean(caps["tachometer"], "capabilities.tachometer", p.tachometer);
    (void)C.boolean(caps["load_rig"], "capabilities.load_rig", p.load_rig);
    for (const char* k : {"lockstep", "sensor_faults", "ground_truth"}) {
      bool v = false;
      if (!C.boolean(caps[k], std::string("capabilities.") + k, v)) continue;
      if (v && p.kind == ActuatorKind::kExternal) {
        C.error(caps[k], std::string("capabilities.") + k, "true",
                std::string("false (") +
                    (std::string(k) == "lockstep" ? "lockstep SYNC is an emulator-only mode; a real actuator runs in real time"
                     : std::string(k) == "sensor_faults" ? "only the emulator injects sensor faults"
                                                         : "only the emulator knows the true state") +
                    ")");
      }
      if (std::string(k) == "lockstep") p.lockstep = v;
      if (std::string(k) == "sensor_faults") p.sensor_faults = v;
      if (std::string(k) == "ground_truth") p.ground_truth = v;
    }
  }
  const YAML::Node rig = root["load_rig"];
  if (C.map(rig, "load_rig")) {
    C.keys(rig, "load_rig", {"topic"});
    (void)C.text(rig["topic"], "load_rig.topic", p.load_rig_topic);
  }
  if (p.load_rig && p.load_rig_topic.empty()) p.load_rig_topic = "finhil/load_command";
  if (!p.load_rig) p.load_rig_topic.clear();

}

/// potentiometer.*, tachometer.* (ranges, rates, ADC calibration), sensor_source, rates, amplifier, watchdog.
void parse_sensors(Checker& C, const YAML::Node& root, ActuatorProfile& p) {
  const YAML::Node pot = root["potentiometer"], tach = root["tachometer"];
  if (p.from_card && (pot.IsDefined() || tach.IsDefined()))
    C.error(pot.IsDefined() ? pot : tach, pot.IsDefined() ? "potentiometer" : "tachometer", "(a map)",
            "no entry (with `sensors: card` the plant card describes the sensors)");
  if (C.map(pot, "potentiometer")) {
    C.keys(pot, "potentiometer", {"range_min_deg", "range_max_deg", "rate_hz", "adc_bits", "offset_deg", "gain"});
    double v = 0.0;
    (void)integer(C, pot["adc_bits"], "potentiometer.adc_bits", 2, 16, p.safety.pot_adc_bits);
    if (C.number(pot["offset_deg"], "potentiometer.offset_deg", v, -93.8, 93.8)) p.safety.pot_offset_rad = v * kDeg;
    (void)C.number(pot["gain"], "potentiometer.gain", p.safety.pot_gain, 0.5, 2.0);
    if (C.number(pot["range_min_deg"], "potentiometer.range_min_deg", v, -93.8, 93.8)) p.pot_range_min_rad = v * kDeg;
    if (C.number(pot["range_max_deg"], "potentiometer.range_max_deg", v, -93.8, 93.8)) p.pot_range_max_rad = v * kDeg;
    (void)C.number(pot["rate_hz"], "potentiometer.rate_hz", p.pot_rate_hz, 1.0, 10000.0);
    if (!(p.pot_range_min_rad < p.pot_range_max_rad))
      C.error(pot, "potentiometer", fmt(p.pot_range_min_rad / kDeg) + " .. " + fmt(p.pot_range_max_rad / kDeg),
              "range_min_deg < range_max_deg");
  }
  if (C.map(tach, "tachometer")) {
    C.keys(tach, "tachometer", {"rate_hz", "range_radps", "adc_bits", "offset_radps", "gain"});
    (void)integer(C, tach["adc_bits"], "tachometer.adc_bits", 2, 16, p.safety.tach_adc_bits);
    (void)C.number(tach["offset_radps"], "tachometer.offset_radps", p.safety.tach_offset_radps, -655.34, 655.34);
    (void)C.number(tach["gain"], "tachometer.gain", p.safety.tach_gain, 0.5, 2.0);
    (void)C.number(tach["rate_hz"], "tachometer.rate_hz", p.tach_rate_hz, 1.0, 10000.0);
    (void)C.number(tach["range_radps"], "tachometer.range_radps", p.tach_range_radps, 0.0, 655.34, true);
    if (!p.tachometer)
      C.error(tach, "tachometer", "(a map)", "no entry (capabilities.tachometer is false)");
  }
  (void)C.number(root["status_rate_hz"], "status_rate_hz", p.status_rate_hz, 1.0, 1000.0);
  (void)C.number(root["heartbeat_rate_hz"], "heartbeat_rate_hz", p.heartbeat_rate_hz, 0.5, 100.0);
  const YAML::Node amp = root["amplifier"];
  if (C.map(amp, "amplifier")) {
    C.keys(amp, "amplifier", {"u_c_max_V"});
    (void)C.number(amp["u_c_max_V"], "amplifier.u_c_max_V", p.u_c_max_V, 0.0, 32.767, true);
  }
  (void)C.number(root["watchdog_s"], "watchdog_s", p.watchdog_s, 0.0, 1.0, true);
  // which signals the controller reads: the calibrated Pot_Angle/Tach_Speed (default) or the raw counts
  // converted with the declared calibration above
  std::string source = "angle";
  if (C.text(root["sensor_source"], "sensor_source", source)) {
    if (source != "angle" && source != "counts")
      C.error(root["sensor_source"], "sensor_source", source, "angle (Pot_Angle/Tach_Speed) or counts");
    if (p.from_card)
      C.error(root["sensor_source"], "sensor_source", source, "no entry (the emulator's node option decides)");
  }
  p.safety.pot_source_counts = source == "counts";
}

/// safety.* (soft limits, timeouts, pre-run, plausibility, fault reset).
void parse_safety(Checker& C, const YAML::Node& s, ActuatorProfile& p) {
  hil_io::SafetyConfig& sc = p.safety;
  if (C.map(s, "safety")) {
    C.keys(s, "safety", {"soft_limit_deg", "soft_limit_min_deg", "soft_limit_max_deg", "rate_limit_deg_s",
                         "limit_debounce_samples", "ramp_time_s", "e2e_burst_errors", "e2e_burst_window_s",
                         "heartbeat_timeout_s", "sensor_timeout_s", "status_timeout_s", "prerun_window_s",
                         "prerun_min_sensor_frames", "fault_reset", "stuck_pot_motion_deg", "stuck_pot_command_V",
                         "stuck_pot_command_s", "pot_tach_disagree_deg", "pot_tach_window_s", "end_stop_stops"});
    double v = 0.0;
    if (C.number(s["soft_limit_deg"], "safety.soft_limit_deg", v, 0.0, 93.8, true)) {
      sc.angle_min_rad = -v * kDeg;
      sc.angle_max_rad = v * kDeg;
      if (s["soft_limit_min_deg"].IsDefined() || s["soft_limit_max_deg"].IsDefined())
        C.error(s["soft_limit_deg"], "safety.soft_limit_deg", s["soft_limit_deg"].Scalar(),
                "either soft_limit_deg or soft_limit_min_deg/soft_limit_max_deg, not both");
    }
    if (C.number(s["soft_limit_min_deg"], "safety.soft_limit_min_deg", v, -93.8, 93.8)) sc.angle_min_rad = v * kDeg;
    if (C.number(s["soft_limit_max_deg"], "safety.soft_limit_max_deg", v, -93.8, 93.8)) sc.angle_max_rad = v * kDeg;
    if (C.number(s["rate_limit_deg_s"], "safety.rate_limit_deg_s", v, 0.0, 100000.0)) sc.rate_max_radps = v * kDeg;
    if (C.number(s["limit_debounce_samples"], "safety.limit_debounce_samples", v, 1, 1000))
      sc.limit_debounce_samples = static_cast<int>(v);
    (void)C.number(s["ramp_time_s"], "safety.ramp_time_s", sc.ramp_time_s, 0.0, 2.0);
    if (C.number(s["e2e_burst_errors"], "safety.e2e_burst_errors", v, 1, hil_io::kMaxBurstErrors))
      sc.e2e_burst_errors = static_cast<std::uint32_t>(v);
    (void)C.number(s["e2e_burst_window_s"], "safety.e2e_burst_window_s", sc.e2e_burst_window_s, 0.0, 60.0, true);
    (void)C.number(s["heartbeat_timeout_s"], "safety.heartbeat_timeout_s", sc.heartbeat_timeout_s, 0.0, 60.0, true);
    (void)C.number(s["sensor_timeout_s"], "safety.sensor_timeout_s", sc.sensor_timeout_s, 0.0, 60.0, true);
    (void)C.number(s["status_timeout_s"], "safety.status_timeout_s", sc.status_timeout_s, 0.0, 60.0);
    if (C.number(s["prerun_window_s"], "safety.prerun_window_s", p.prerun_window_s, 0.0, 60.0, true))
      sc.prerun_window_s = p.prerun_window_s;
    if (C.number(s["prerun_min_sensor_frames"], "safety.prerun_min_sensor_frames", v, 0, 100000))
      sc.prerun_min_sensor_frames = static_cast<std::uint32_t>(v);
    (void)C.boolean(s["fault_reset"], "safety.fault_reset", sc.fault_reset);
    (void)C.boolean(s["end_stop_stops"], "safety.end_stop_stops", sc.end_stop_stops);
    if (C.number(s["stuck_pot_motion_deg"], "safety.stuck_pot_motion_deg", v, 0.0, 90.0))
      sc.stuck_pot_motion_rad = v * kDeg;
    (void)C.number(s["stuck_pot_command_V"], "safety.stuck_pot_command_V", sc.stuck_pot_command_V, 0.0, 32.767);
    (void)C.number(s["stuck_pot_command_s"], "safety.stuck_pot_command_s", sc.stuck_pot_command_s, 0.0, 10.0);
    if (C.number(s["pot_tach_disagree_deg"], "safety.pot_tach_disagree_deg", v, 0.0, 90.0))
      sc.pot_tach_disagree_rad = v * kDeg;
    (void)C.number(s["pot_tach_window_s"], "safety.pot_tach_window_s", sc.pot_tach_window_s, 0.0, 0.06, true);
    for (const char* k : {"limit_debounce_samples", "e2e_burst_errors", "prerun_min_sensor_frames"}) {
      const YAML::Node n = s[k];
      if (n.IsDefined() && n.IsScalar()) {
        try {
          const double d = n.as<double>();
          if (d != std::floor(d)) C.error(n, std::string("safety.") + k, n.Scalar(), "an integer");
        } catch (const YAML::Exception&) {
        }
      }
    }
  }
}

/// Declared sensors into the safety limits; timeouts against the declared rates; hil_io::validate.
void check_consistency(Checker& C, const YAML::Node& s, ActuatorProfile& p) {
  hil_io::SafetyConfig& sc = p.safety;
  if (!p.from_card) {
    sc.pot_range_min_rad = p.pot_range_min_rad;
    sc.pot_range_max_rad = p.pot_range_max_rad;
    sc.pot_rate_hz = p.pot_rate_hz;
    sc.use_tachometer = p.tachometer;
    sc.tach_range_radps = p.tach_range_radps;
    // heartbeat / status timeouts must allow the declared rates (≥ 2 periods)
    if (sc.heartbeat_timeout_s < 2.0 / p.heartbeat_rate_hz)
      C.error(s["heartbeat_timeout_s"], "safety.heartbeat_timeout_s", fmt(sc.heartbeat_timeout_s),
              "≥ 2 heartbeat periods (" + fmt(2.0 / p.heartbeat_rate_hz) + " s at heartbeat_rate_hz " +
                  fmt(p.heartbeat_rate_hz) + ")");
    if (sc.status_timeout_s > 0.0 && sc.status_timeout_s < 2.0 / p.status_rate_hz)
      C.error(s["status_timeout_s"], "safety.status_timeout_s", fmt(sc.status_timeout_s),
              "≥ 2 status periods (" + fmt(2.0 / p.status_rate_hz) + " s)");
    if (sc.sensor_timeout_s < 2.0 / p.pot_rate_hz)
      C.error(s["sensor_timeout_s"], "safety.sensor_timeout_s", fmt(sc.sensor_timeout_s),
              "≥ 2 POT periods (" + fmt(2.0 / p.pot_rate_hz) + " s)");
  }
  if (C.ok()) {
    // the card decides the pot range of an emulator at negotiation time; check against the wire range here
    hil_io::SafetyConfig probe = sc;
    if (p.from_card) {
      probe.pot_range_min_rad = -kPotWireMax;
      probe.pot_range_max_rad = kPotWireMax;
    }
    if (const std::string err = hil_io::validate(probe); !err.empty()) C.error(s, "safety", "", err);
  }
}

}  // namespace

ActuatorProfile parse_actuator_profile(const std::string& yaml_text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ProfileError(origin + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                       ": YAML syntax error: " + e.msg);
  }
  Checker C(origin);
  if (!root.IsMap()) {
    C.error(root, "(document)", root.IsScalar() ? root.Scalar() : "", "a map of profile keys");
    C.finish();
  }
  C.keys(root, "", {"schema", "name", "description", "kind", "bus", "node_id", "sensors", "capabilities", "load_rig",
                    "potentiometer", "tachometer", "sensor_source", "status_rate_hz", "heartbeat_rate_hz", "amplifier",
                    "watchdog_s", "safety"});
  ActuatorProfile p = parse_identity(C, root, origin);
  parse_capabilities(C, root, p);
  parse_sensors(C, root, p);
  parse_safety(C, root["safety"], p);
  check_consistency(C, root["safety"], p);
  C.finish();
  return p;
}

ActuatorProfile load_actuator_profile(const std::string& path) {
  // Only a regular file of at most 64 MiB is read (a FIFO would block, a device never end).
  std::error_code fe;
  if (!std::filesystem::is_regular_file(path, fe) || std::filesystem::file_size(path, fe) > (64u << 20))
    throw ProfileError(path + ": cannot open the actuator profile (not a regular file of at most 64 MiB)");
  std::ifstream in(path);
  if (!in) throw ProfileError(path + ": cannot open the actuator profile");
  std::stringstream ss;
  ss << in.rdbuf();
  ActuatorProfile p = parse_actuator_profile(ss.str(), path);
  p.path = path;
  return p;
}

ActuatorProfile resolve_actuator_profile(const std::string& name_or_path, const std::string& config_dir) {
  // config/actuators/emulator.yaml, if present, wins over the built-in default emulator profile
  std::error_code ec;
  if (fs::is_regular_file(name_or_path, ec)) return load_actuator_profile(name_or_path);
  std::string dir = config_dir;
  if (dir.empty()) {
    const char* env = std::getenv("FINHIL_CONFIG_DIR");
    dir = env != nullptr && *env != '\0' ? env : "config";
  }
  const std::string name = name_or_path.empty() ? "emulator" : name_or_path;
  const fs::path candidate = fs::path(dir) / "actuators" / (name + ".yaml");
  if (fs::is_regular_file(candidate, ec)) return load_actuator_profile(candidate.string());
  if (name == "emulator") return default_emulator_profile();
  throw ProfileError(name_or_path + ": no such actuator profile (neither a file nor " + candidate.string() + ")");
}

std::vector<std::string> provided_capabilities(const ActuatorProfile& p, const RunSpec& run) {
  std::set<std::string> caps;
  bool tach = p.tachometer;
  if (p.from_card) {
    try {
      tach = run_card(run).tach.present;
    } catch (const std::exception&) {
      tach = false;
    }
  }
  if (tach) caps.insert("tachometer");
  if (p.load_rig) caps.insert("load_rig");
  if (p.lockstep) caps.insert("lockstep");
  if (p.sensor_faults) caps.insert("sensor_faults");
  if (p.ground_truth) caps.insert("ground_truth");
  return {caps.begin(), caps.end()};
}

TimeMode effective_time_mode(const ActuatorProfile& p, const RunSpec& run) noexcept {
  if (run.time_mode_pinned) return run.plan.time_mode;
  return p.lockstep ? TimeMode::kLockstep : TimeMode::kRealtime;
}

Negotiation negotiate(const ActuatorProfile& p, const RunSpec& run) {
  Negotiation n;
  n.time_mode = effective_time_mode(p, run);
  n.start_plant = p.kind == ActuatorKind::kEmulator;
  n.truth = p.kind == ActuatorKind::kEmulator;
  n.can_uri = p.kind == ActuatorKind::kExternal ? p.bus : run.plan.can_uri;
  n.prerun_window_s = p.prerun_window_s;
  const std::string who = "actuator '" + p.name + "'";
  auto error = [&](std::string why) {
    n.decision = Decision::kError;
    n.reason = std::move(why);
    return n;
  };

  plant::PlantParams card;
  try {
    card = run_card(run);
  } catch (const std::exception& e) {
    return error(std::string("plant card of run ") + run.plan.run_id + ": " + e.what());
  }

  // ---- contradictions (bad input)
  if (p.kind == ActuatorKind::kExternal && !run.plan.can_uri.empty() && run.plan.can_uri != p.bus)
    return error("scenario '" + run.plan.scenario + "' pins can_uri '" + run.plan.can_uri + "' but " + who +
                 " is on '" + p.bus + "'");

  hil_io::RunSafetyInputs in;
  in.gear_ratio = card.gear();
  in.lockstep = n.time_mode == TimeMode::kLockstep;
  in.control_period_s = run.plan.control_period_s;
  in.controller_uses_tachometer = true;  // the controller node refines it with its design (uses_tachometer)
  in.sensors_from_card = p.from_card;
  {
    const double k = card.pot.shaft == plant::PotentiometerParams::Shaft::kMotor ? card.gear() : 1.0;
    in.card_pot_min_rad = card.pot.range_min * k;
    in.card_pot_max_rad = card.pot.range_max * k;
  }
  in.card_pot_rate_hz = card.pot.rate_hz;
  in.card_tach_present = card.tach.present;
  in.card_tach_range_radps = card.tach.v_range / card.tach.volts_per_krpm * 1000.0 * kRpmToRadps;
  // the profile's soft limits, checked against the reference before they are clamped into the pot range
  const double lim = std::min(p.safety.angle_max_rad, -p.safety.angle_min_rad);
  hil_io::SafetyConfig s = hil_io::resolve_for_run(p.safety, in);
  const double control_rate = 1.0 / run.plan.control_period_s;
  // the soft limits must not cut through the commanded motion
  const double peak = controller::peak_abs_fin(run.plan.reference, card.gear());
  const double peak_lim = std::min({lim, s.angle_max_rad, -s.angle_min_rad});
  if (peak > peak_lim)
    return error("scenario '" + run.plan.scenario + "' commands a peak fin angle of " + fmt(peak / kDeg) +
                 " deg, beyond the soft limit " + fmt(peak_lim / kDeg) + " deg of " + who);
  if (const std::string err = hil_io::validate(s); !err.empty()) return error(who + ": " + err);
  n.safety = s;

  // ---- capabilities (skip with the reason)
  const std::vector<std::string> have = provided_capabilities(p, run);
  for (const auto& need : run.requires_caps) {
    if (std::find(have.begin(), have.end(), need) == have.end()) n.missing.push_back(need);
  }
  if (!n.missing.empty()) {
    std::string why = who + " lacks ";
    for (std::size_t i = 0; i < n.missing.size(); ++i) {
      const std::string& m = n.missing[i];
      if (i > 0) why += "; ";
      why += m;
      if (m == "tachometer") why += " (the controller or a tach fault needs TACH 0x281)";
      if (m == "load_rig") why += " (the scenario commands a load the actuator cannot apply without a load rig)";
      if (m == "lockstep") why += " (time_mode lockstep is emulator-only; a real actuator runs in real time)";
      if (m == "sensor_faults") why += " (sensor faults are injected by the emulator)";
      if (m == "ground_truth") why += " (expect: outside_certificate needs the true state)";
    }
    n.decision = Decision::kSkip;
    n.reason = why;
    return n;
  }
  const double pot_rate = p.from_card ? card.pot.rate_hz : p.pot_rate_hz;
  if (n.time_mode == TimeMode::kRealtime && pot_rate < control_rate * (1.0 - 1e-9)) {
    n.decision = Decision::kSkip;
    n.missing.push_back("pot_rate");
    n.reason = who + " streams POT at " + fmt(pot_rate) + " Hz, slower than the control rate " + fmt(control_rate) +
               " Hz of scenario '" + run.plan.scenario + "'";
    return n;
  }
  return n;
}

std::string describe_calibration(const hil_io::SafetyConfig& s, bool tachometer) {
  std::ostringstream o;
  o << "controller reads " << (s.pot_source_counts ? "Pot_Counts/Tach_Counts" : "Pot_Angle/Tach_Speed") << "; POT "
    << s.pot_adc_bits << "-bit over " << fmt(s.pot_range_min_rad / kDeg) << " .. " << fmt(s.pot_range_max_rad / kDeg)
    << " deg, gain " << fmt(s.pot_gain) << ", offset " << fmt(s.pot_offset_rad / kDeg) << " deg (1 LSB "
    << fmt(hil_io::pot_lsb_rad(s) / kDeg) << " deg)";
  if (tachometer)
    o << "; TACH " << s.tach_adc_bits << "-bit signed, ±" << fmt(s.tach_range_radps) << " rad/s, gain "
      << fmt(s.tach_gain) << ", offset " << fmt(s.tach_offset_radps) << " rad/s";
  return o.str();
}

std::string describe(const ActuatorProfile& p) {
  std::ostringstream o;
  o << "actuator profile '" << p.name << "' (" << to_string(p.kind) << ")";
  if (!p.path.empty()) o << " from " << p.path;
  o << "\n";
  if (!p.description.empty()) o << "  " << p.description << "\n";
  o << "  bus: " << (p.kind == ActuatorKind::kEmulator ? "the bench's per-slot bus (starts finhil-plant)" : p.bus)
    << "\n";
  o << "  capabilities:";
  if (p.from_card) o << " tachometer(card)";
  else if (p.tachometer) o << " tachometer";
  if (p.load_rig) o << " load_rig(" << p.load_rig_topic << ")";
  if (p.lockstep) o << " lockstep";
  if (p.sensor_faults) o << " sensor_faults";
  if (p.ground_truth) o << " ground_truth";
  o << "\n";
  if (p.from_card) {
    o << "  sensors: from the plant card of each run\n";
  } else {
    o << "  potentiometer: " << fmt(p.pot_range_min_rad / kDeg) << " .. " << fmt(p.pot_range_max_rad / kDeg)
      << " deg at " << fmt(p.pot_rate_hz) << " Hz";
    if (p.tachometer) o << "; tachometer ±" << fmt(p.tach_range_radps) << " rad/s at " << fmt(p.tach_rate_hz) << " Hz";
    o << "; status " << fmt(p.status_rate_hz) << " Hz; heartbeat " << fmt(p.heartbeat_rate_hz) << " Hz\n";
    o << "  calibration: " << describe_calibration(p.safety, p.tachometer) << "\n";
  }
  const auto& s = p.safety;
  o << "  safety: soft limits " << fmt(s.angle_min_rad / kDeg) << " .. " << fmt(s.angle_max_rad / kDeg) << " deg, "
    << "rate " << fmt(s.rate_max_radps / kDeg) << " deg/s, ramp " << fmt(s.ramp_time_s) << " s, E2E burst "
    << s.e2e_burst_errors << " in " << fmt(s.e2e_burst_window_s) << " s, heartbeat timeout "
    << fmt(s.heartbeat_timeout_s) << " s, sensor timeout " << fmt(s.sensor_timeout_s) << " s, status timeout "
    << fmt(s.status_timeout_s) << " s, pre-run window " << fmt(p.prerun_window_s) << " s\n";
  return o.str();
}

}  // namespace finhil::bench
