// finhil::bench — RunSpec ⇄ JSON (plan.json of the run records, docs/records.md).
#include <nlohmann/json.hpp>

#include <stdexcept>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

namespace {
template <typename E, std::size_t N>
E from_name(const std::string& s, const char* const (&names)[N], const char* what) {
  for (std::size_t i = 0; i < N; ++i)
    if (s == names[i]) return static_cast<E>(i);
  throw std::runtime_error(std::string("plan.json: unknown ") + what + " '" + s + "'");
}
const char* const kTimeMode[] = {"lockstep", "realtime"};
const char* const kRefKind[] = {"constant", "sine", "step", "chirp", "square", "trapezoid", "piecewise"};
const char* const kRefAxis[] = {"fin", "motor"};
const char* const kLoadModel[] = {"eq14", "eq15"};
const char* const kSensorFault[] = {"tach_loss", "tach_stuck", "tach_noise_burst", "pot_stuck", "pot_noise_burst"};
const char* const kCanFault[] = {"drop", "delay", "corrupt", "repeat", "stuck", "babble", "bus_off"};
const char* const kExpect[] = {"pass", "fail", "outside_certificate", "error"};

nlohmann::json kvs_to_json(const std::vector<KeyValue>& kvs) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& kv : kvs) a.push_back({{"key", kv.key}, {"value", kv.value}});
  return a;
}
std::vector<KeyValue> kvs_from_json(const nlohmann::json& a) {
  std::vector<KeyValue> v;
  for (const auto& e : a) v.push_back({e.at("key").get<std::string>(), e.at("value").get<std::string>()});
  return v;
}
}  // namespace

const char* to_string(TimeMode v) noexcept { return kTimeMode[static_cast<std::size_t>(v)]; }
const char* to_string(RefKind v) noexcept { return kRefKind[static_cast<std::size_t>(v)]; }
const char* to_string(RefAxis v) noexcept { return kRefAxis[static_cast<std::size_t>(v)]; }
const char* to_string(LoadModelKind v) noexcept { return kLoadModel[static_cast<std::size_t>(v)]; }
const char* to_string(SensorFaultKind v) noexcept { return kSensorFault[static_cast<std::size_t>(v)]; }
const char* to_string(CanFaultKind v) noexcept { return kCanFault[static_cast<std::size_t>(v)]; }
const char* to_string(Expect v) noexcept { return kExpect[static_cast<std::size_t>(v)]; }

nlohmann::json to_json(const RunSpec& r) {
  using nlohmann::json;
  const Plan& p = r.plan;
  json j;
  j["schema"] = "finhil.plan/1";
  j["run_id"] = p.run_id;
  j["suite"] = p.suite;
  j["scenario"] = p.scenario;
  j["seed"] = p.seed;
  j["time_mode"] = to_string(p.time_mode);
  j["duration_s"] = p.duration_s;
  j["settle_time_s"] = p.settle_time_s;
  j["control_period_s"] = p.control_period_s;
  j["start_delay_s"] = p.start_delay_s;
  j["plant_card_yaml"] = p.plant_card_yaml;
  j["plant_overrides"] = kvs_to_json(p.plant_overrides);
  j["controller"] = {{"name", p.controller.name}, {"params", kvs_to_json(p.controller.params)}};
  if (!r.controller_profile.kind.empty()) {
    const RunControllerProfile& cp = r.controller_profile;
    j["controller_profile"] = {{"name", cp.name},
                               {"path", cp.path},
                               {"kind", cp.kind},
                               {"bus", cp.bus},
                               {"answer_deadline_s", cp.answer_deadline_s},
                               {"prerun_window_s", cp.prerun_window_s},
                               {"uses_tachometer", cp.uses_tachometer},
                               {"certificate", cp.certificate_json.empty() ? json(nullptr)
                                                                           : json::parse(cp.certificate_json)}};
  }
  const Reference& ref = p.reference;
  j["reference"] = {{"kind", bench::to_string(ref.kind)},  // the YAML spelling (kTable → "piecewise")
                    {"axis", bench::to_string(ref.axis)},
                    {"amplitude_rad", ref.amplitude_rad},
                    {"offset_rad", ref.offset_rad},
                    {"frequency_hz", ref.frequency_hz},
                    {"frequency_end_hz", ref.frequency_end_hz},
                    {"phase_rad", ref.phase_rad},
                    {"t_start_s", ref.t_start_s},
                    {"ramp_s", ref.ramp_s},
                    {"hold_s", ref.hold_s},
                    {"sweep_s", ref.sweep_s},
                    {"table_t_s", ref.table_t_s},
                    {"table_value_rad", ref.table_value_rad}};
  json load = json::array();
  for (const auto& s : p.load)
    load.push_back({{"t_start_s", s.t_start_s}, {"model", to_string(s.model)}, {"d", s.d},
                    {"extra_torque_nm", s.extra_torque_nm}});
  j["load"] = load;
  json flow = json::array();
  for (const auto& s : p.flow) flow.push_back({{"t_start_s", s.t_start_s}, {"u_mps", s.u_mps}, {"ramp_s", s.ramp_s}});
  j["flow"] = flow;
  json sf = json::array();
  for (const auto& s : p.sensor_faults)
    sf.push_back({{"kind", to_string(s.kind)}, {"t_start_s", s.t_start_s}, {"t_end_s", s.t_end_s}, {"value", s.value}});
  j["sensor_faults"] = sf;
  json cf = json::array();
  for (const auto& c : p.can_faults)
    cf.push_back({{"kind", to_string(c.kind)},
                  {"can_id", c.can_id},
                  {"node_id", c.node_id},
                  {"probability", c.probability},
                  {"delay_s", c.delay_s},
                  {"jitter_s", c.jitter_s},
                  {"t_start_s", c.t_start_s},
                  {"t_end_s", c.t_end_s}});
  j["can_faults"] = cf;
  j["can_uri"] = p.can_uri;
  j["watchdog_s"] = p.watchdog_s;
  // beyond the Plan
  json crit = json::object();
  const Criteria& c = r.criteria;
  if (c.rms_fin_error_deg_max) crit["rms_fin_error_deg_max"] = *c.rms_fin_error_deg_max;
  if (c.peak_fin_error_deg_max) crit["peak_fin_error_deg_max"] = *c.peak_fin_error_deg_max;
  if (c.margin_min) crit["margin_min"] = *c.margin_min;
  if (c.margin_disabled) crit["margin_min"] = nullptr;
  if (c.saturation_fraction_max) crit["saturation_fraction_max"] = *c.saturation_fraction_max;
  if (c.deadline_misses_max) crit["deadline_misses_max"] = *c.deadline_misses_max;
  if (c.e2e_errors_max) crit["e2e_errors_max"] = *c.e2e_errors_max;
  if (c.entered_certificate) crit["entered_certificate"] = *c.entered_certificate;
  for (const auto& [k, v] : c.more) crit[k] = v;
  j["criteria"] = crit;
  if (!r.compare_group.empty()) j["compare_group"] = r.compare_group;
  if (r.u_c_max_V > 0.0) j["u_c_max_V"] = r.u_c_max_V;
  j["expect"] = to_string(r.expect);
  j["requires"] = r.requires_caps;
  json sw = json::object();
  for (const auto& [k, v] : r.sweep_values) sw[k] = v;
  j["sweep"] = {{"index", r.index}, {"runs", r.runs_in_scenario}, {"values", sw}};
  j["outside_box"] = r.outside_box;
  j["description"] = r.description;
  j["plant_card"] = r.plant_card_path;
  j["source"] = {{"file", r.source_file}, {"line", r.source_line}};
  return j;
}

RunSpec run_spec_from_json(const nlohmann::json& j) {
  RunSpec r;
  try {
    Plan& p = r.plan;
    p.run_id = j.at("run_id").get<std::string>();
    p.suite = j.at("suite").get<std::string>();
    p.scenario = j.at("scenario").get<std::string>();
    p.seed = j.at("seed").get<std::uint64_t>();
    p.time_mode = from_name<TimeMode>(j.at("time_mode").get<std::string>(), kTimeMode, "time_mode");
    p.duration_s = j.at("duration_s").get<double>();
    p.settle_time_s = j.at("settle_time_s").get<double>();
    p.control_period_s = j.at("control_period_s").get<double>();
    p.start_delay_s = j.at("start_delay_s").get<double>();
    p.plant_card_yaml = j.at("plant_card_yaml").get<std::string>();
    p.plant_overrides = kvs_from_json(j.at("plant_overrides"));
    p.controller.name = j.at("controller").at("name").get<std::string>();
    p.controller.params = kvs_from_json(j.at("controller").at("params"));
    if (j.contains("controller_profile") && j["controller_profile"].is_object()) {
      const auto& c = j["controller_profile"];
      RunControllerProfile& cp = r.controller_profile;
      cp.name = c.value("name", "");
      cp.path = c.value("path", "");
      cp.kind = c.value("kind", "");
      cp.bus = c.value("bus", "");
      cp.answer_deadline_s = c.value("answer_deadline_s", 0.0);
      cp.prerun_window_s = c.value("prerun_window_s", 0.0);
      cp.uses_tachometer = c.value("uses_tachometer", true);
      if (c.contains("certificate") && c["certificate"].is_object()) cp.certificate_json = c["certificate"].dump();
    }
    const auto& jr = j.at("reference");
    Reference& ref = p.reference;
    ref.kind = from_name<RefKind>(jr.at("kind").get<std::string>(), kRefKind, "reference kind");
    ref.axis = from_name<RefAxis>(jr.at("axis").get<std::string>(), kRefAxis, "reference axis");
    ref.amplitude_rad = jr.at("amplitude_rad").get<double>();
    ref.offset_rad = jr.at("offset_rad").get<double>();
    ref.frequency_hz = jr.at("frequency_hz").get<double>();
    ref.frequency_end_hz = jr.at("frequency_end_hz").get<double>();
    ref.phase_rad = jr.at("phase_rad").get<double>();
    ref.t_start_s = jr.at("t_start_s").get<double>();
    ref.ramp_s = jr.at("ramp_s").get<double>();
    ref.hold_s = jr.at("hold_s").get<double>();
    ref.sweep_s = jr.at("sweep_s").get<double>();
    ref.table_t_s = jr.at("table_t_s").get<std::vector<double>>();
    ref.table_value_rad = jr.at("table_value_rad").get<std::vector<double>>();
    for (const auto& s : j.at("load")) {
      LoadSegment seg;
      seg.t_start_s = s.at("t_start_s").get<double>();
      seg.model = from_name<LoadModelKind>(s.at("model").get<std::string>(), kLoadModel, "load model");
      seg.d = s.at("d").get<std::array<double, 5>>();
      seg.extra_torque_nm = s.at("extra_torque_nm").get<double>();
      p.load.push_back(seg);
    }
    for (const auto& s : j.at("flow"))
      p.flow.push_back({s.at("t_start_s").get<double>(), s.at("u_mps").get<double>(), s.at("ramp_s").get<double>()});
    for (const auto& s : j.at("sensor_faults"))
      p.sensor_faults.push_back({from_name<SensorFaultKind>(s.at("kind").get<std::string>(), kSensorFault, "sensor fault"),
                                 s.at("t_start_s").get<double>(), s.at("t_end_s").get<double>(),
                                 s.at("value").get<double>()});
    for (const auto& s : j.at("can_faults")) {
      CanFault c;
      c.kind = from_name<CanFaultKind>(s.at("kind").get<std::string>(), kCanFault, "CAN fault");
      c.can_id = s.at("can_id").get<std::uint32_t>();
      c.node_id = s.at("node_id").get<std::uint8_t>();
      c.probability = s.at("probability").get<double>();
      c.delay_s = s.at("delay_s").get<double>();
      c.jitter_s = s.at("jitter_s").get<double>();
      c.t_start_s = s.at("t_start_s").get<double>();
      c.t_end_s = s.at("t_end_s").get<double>();
      p.can_faults.push_back(c);
    }
    p.can_uri = j.at("can_uri").get<std::string>();
    p.watchdog_s = j.at("watchdog_s").get<double>();
    const auto& c = j.at("criteria");
    Criteria& cr = r.criteria;
    if (c.contains("rms_fin_error_deg_max")) cr.rms_fin_error_deg_max = c["rms_fin_error_deg_max"].get<double>();
    if (c.contains("peak_fin_error_deg_max")) cr.peak_fin_error_deg_max = c["peak_fin_error_deg_max"].get<double>();
    if (c.contains("margin_min")) {
      if (c["margin_min"].is_null())
        cr.margin_disabled = true;
      else
        cr.margin_min = c["margin_min"].get<double>();
    }
    if (c.contains("saturation_fraction_max")) cr.saturation_fraction_max = c["saturation_fraction_max"].get<double>();
    if (c.contains("deadline_misses_max")) cr.deadline_misses_max = c["deadline_misses_max"].get<std::uint64_t>();
    if (c.contains("e2e_errors_max")) cr.e2e_errors_max = c["e2e_errors_max"].get<std::uint64_t>();
    if (c.contains("entered_certificate")) cr.entered_certificate = c["entered_certificate"].get<bool>();
    static const char* const typed[] = {"rms_fin_error_deg_max", "peak_fin_error_deg_max", "margin_min",
                                        "saturation_fraction_max", "deadline_misses_max", "e2e_errors_max",
                                        "entered_certificate"};
    for (const auto& [k, v] : c.items()) {
      bool is_typed = false;
      for (const char* t : typed) is_typed = is_typed || k == t;
      if (!is_typed) cr.more[k] = v.get<double>();
    }
    r.compare_group = j.value("compare_group", std::string());
    r.u_c_max_V = j.value("u_c_max_V", 0.0);
    r.expect = from_name<Expect>(j.at("expect").get<std::string>(), kExpect, "expect");
    r.requires_caps = j.at("requires").get<std::vector<std::string>>();
    if (j.contains("sweep")) {
      const auto& sw = j["sweep"];
      r.index = sw.value("index", std::size_t{0});
      r.runs_in_scenario = sw.value("runs", std::size_t{1});
      if (sw.contains("values"))
        for (const auto& [k, v] : sw["values"].items()) r.sweep_values.emplace_back(k, v.get<double>());
    }
    if (j.contains("outside_box")) r.outside_box = j["outside_box"].get<std::vector<std::string>>();
    r.description = j.value("description", std::string());
    r.plant_card_path = j.value("plant_card", std::string());
    if (j.contains("source")) {
      r.source_file = j["source"].value("file", std::string());
      r.source_line = j["source"].value("line", 0);
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("plan.json: ") + e.what());
  }
  return r;
}

}  // namespace finhil::bench
