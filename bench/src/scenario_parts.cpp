// finhil::bench — the parts of a scenario: the reference (with CSV tables), the disturbance schedule, sensor and
// CAN faults, the pass criteria (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include <sstream>

#include "finhil/plant/plan_limits.hpp"
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench::detail {

// ------------------------------------------------------------------------------------------------ reference
std::optional<std::vector<std::pair<double, double>>> Loader::read_csv(const Field& f, const std::string& path) {
  auto text = read_reference(f, path, "CSV file");
  if (!text) return std::nullopt;
  std::istringstream in(std::move(*text));
  std::vector<std::pair<double, double>> rows;
  std::string line;
  int lineno = 0;
  bool header = false;
  double scale = kDeg;
  const std::size_t before = diags.size();
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      const auto a = c.find_first_not_of(" \t");
      const auto b = c.find_last_not_of(" \t");
      cells.push_back(a == std::string::npos ? std::string() : c.substr(a, b - a + 1));
    }
    if (!header) {
      header = true;
      if (cells.size() != 2 || cells[0] != "t_s" || (cells[1] != "value_deg" && cells[1] != "value_rad")) {
        error_at(path, lineno, 1, "header", line, "the header 't_s,value_deg' or 't_s,value_rad'");
        return std::nullopt;
      }
      scale = cells[1] == "value_deg" ? kDeg : 1.0;
      continue;
    }
    if (cells.size() != 2) {
      error_at(path, lineno, 1, "row", line, "two cells: t_s, value");
      continue;
    }
    double v[2];
    bool ok = true;
    int col = 1;
    for (int k = 0; k < 2; ++k) {
      const std::string& s = cells[static_cast<std::size_t>(k)];
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v[k]);
      if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || s.empty() || !std::isfinite(v[k])) {
        error_at(path, lineno, col, k == 0 ? "t_s" : "value", s, "a finite number");
        ok = false;
      }
      col += static_cast<int>(cells[static_cast<std::size_t>(k)].size()) + 1;
    }
    if (!ok) continue;
    if (v[0] < 0.0) {
      error_at(path, lineno, 1, "t_s", cells[0], "a time >= 0");
      continue;
    }
    if (!rows.empty() && !(v[0] > rows.back().first)) {
      error_at(path, lineno, 1, "t_s", cells[0], "strictly increasing times (previous " + fmt_double(rows.back().first) + ")");
      continue;
    }
    rows.emplace_back(v[0], v[1] * scale);
  }
  if (!header) {
    error_at(path, 1, 1, "header", "", "the header 't_s,value_deg' or 't_s,value_rad' (the file is empty)");
    return std::nullopt;
  }
  if (diags.size() != before) return std::nullopt;
  if (rows.size() < 2) {
    error_at(path, lineno, 1, "rows", std::to_string(rows.size()), "at least 2 data rows");
    return std::nullopt;
  }
  return rows;
}

void Loader::parse_reference(const Field& f, Template& t) {
  Reference& ref = t.base.plan.reference;
  FieldMap m;
  const std::vector<std::string> all{"kind",   "axis",  "amplitude_deg", "offset_deg", "frequency_hz",
                                     "frequency_end_hz", "phase_deg", "t_start_s", "ramp_s", "hold_s",
                                     "sweep_s", "file"};
  if (!collect(f, all, m)) return;
  auto kind_it = m.find("kind");
  if (kind_it == m.end()) {
    error(f, "a 'kind:' (" + one_of(kRefKinds) + ")", {}, true);
    return;
  }
  auto k = enumeration(kind_it->second, kRefKinds);
  if (!k) return;
  const std::string kind = kRefKinds[*k];
  static const std::map<std::string, std::pair<std::vector<std::string>, std::vector<std::string>>> spec{
      // kind: {required, optional}
      {"constant", {{}, {"offset_deg"}}},
      {"sine", {{"amplitude_deg", "frequency_hz"}, {"offset_deg", "phase_deg"}}},
      {"step", {{"amplitude_deg"}, {"offset_deg", "t_start_s"}}},
      {"chirp", {{"amplitude_deg", "frequency_hz", "frequency_end_hz", "sweep_s"}, {"offset_deg", "phase_deg", "t_start_s"}}},
      {"square", {{"amplitude_deg", "frequency_hz"}, {"offset_deg", "ramp_s"}}},
      {"trapezoid", {{"amplitude_deg", "ramp_s", "hold_s"}, {"offset_deg", "t_start_s"}}},
      {"piecewise", {{"file"}, {"offset_deg"}}},
  };
  const auto& [req, opt] = spec.at(kind);
  for (const auto& [key, fld] : m) {
    if (key == "kind" || key == "axis") continue;
    if (std::find(req.begin(), req.end(), key) == req.end() && std::find(opt.begin(), opt.end(), key) == opt.end()) {
      std::vector<std::string> ok = req;
      ok.insert(ok.end(), opt.begin(), opt.end());
      error_node(fld.key, fld.file, fld.path, key,
                 "a key of reference kind '" + kind + "': kind, axis" + (ok.empty() ? "" : ", " + join(ok)));
    }
  }
  for (const auto& key : req)
    if (!m.count(key)) error(f, "'" + key + "' (required for reference kind '" + kind + "')", "(missing " + key + ")", true);
  static const std::map<std::string, RefKind> kinds{
      {"constant", RefKind::kConstant}, {"sine", RefKind::kSine},       {"step", RefKind::kStep},
      {"chirp", RefKind::kChirp},       {"square", RefKind::kSquare},   {"trapezoid", RefKind::kTrapezoid},
      {"piecewise", RefKind::kTable}};
  ref.kind = kinds.at(kind);
  if (auto a = m.find("axis"); a != m.end()) {
    if (auto e = enumeration(a->second, {"fin", "motor"})) ref.axis = static_cast<RefAxis>(*e);
  }
  const double duration = t.base.plan.duration_s;
  auto num = [&](const char* key) -> const Field* {
    auto it = m.find(key);
    return it == m.end() ? nullptr : &it->second;
  };
  if (auto* x = num("amplitude_deg")) {
    if (auto v = number(*x)) ref.amplitude_rad = *v * kDeg;
  }
  if (auto* x = num("offset_deg")) {
    if (auto v = number(*x)) ref.offset_rad = *v * kDeg;
  }
  if (auto* x = num("phase_deg")) {
    if (auto v = number(*x)) ref.phase_rad = *v * kDeg;
  }
  if (auto* x = num("frequency_hz")) {
    if (auto v = positive(*x)) ref.frequency_hz = *v;
  }
  if (auto* x = num("frequency_end_hz")) {
    if (auto v = positive(*x)) ref.frequency_end_hz = *v;
  }
  if (auto* x = num("t_start_s")) {
    if (auto v = non_negative(*x)) {
      ref.t_start_s = *v;
      if (duration > 0.0) check_time(*x, *v, duration, false);
    }
  }
  if (auto* x = num("ramp_s")) {
    if (auto v = (kind == "square" ? non_negative(*x) : positive(*x))) ref.ramp_s = *v;
  }
  if (auto* x = num("hold_s")) {
    if (auto v = non_negative(*x)) ref.hold_s = *v;
  }
  if (auto* x = num("sweep_s")) {
    if (auto v = positive(*x)) ref.sweep_s = *v;
  }
  if (kind == "square" && ref.frequency_hz > 0.0 && ref.ramp_s > 0.25 / ref.frequency_hz)
    error(*num("ramp_s"), "an edge time <= a quarter period = " + fmt_double(0.25 / ref.frequency_hz) + " s");
  if (kind == "sine" || kind == "square" || kind == "chirp") {
    const double fmax = std::max(ref.frequency_hz, ref.frequency_end_hz);
    const double nyq = 0.5 / t.base.plan.control_period_s;
    if (fmax >= nyq) {
      const Field* x = num(ref.frequency_end_hz > ref.frequency_hz ? "frequency_end_hz" : "frequency_hz");
      if (x) error(*x, "a frequency below the control rate's Nyquist frequency " + fmt_double(nyq) + " Hz");
    }
  }
  if (auto* x = num("file")) {
    if (auto s = string(*x)) {
      const std::string path = resolve(*x->file, *s);
      if (auto rows = read_csv(*x, path)) {
        for (const auto& [tt, v] : *rows) {
          ref.table_t_s.push_back(tt);
          ref.table_value_rad.push_back(v);
        }
      }
    }
  }
}

bool Loader::check_reference_limit(const RunSpec& r, const PlantInfo& p, const Field& where) {
  if (!p.ok) return true;
  const double gear = p.params.gear();
  const double peak = controller::peak_abs_fin(r.plan.reference, gear);
  if (peak > p.params.theta_L_max * (1.0 + 1e-12)) {
    error(where,
          "a reference whose peak fin angle (" + fmt_double(peak / kDeg) + " deg) stays within the plant's theta_L_max = " +
              fmt_double(p.params.theta_L_max / kDeg) + " deg" +
              (r.plan.reference.axis == RefAxis::kMotor ? " (motor axis: fin = K1*K2*motor = " + fmt_double(gear) + "*motor)"
                                                        : ""),
          {}, false);
    return false;
  }
  return true;
}

// ------------------------------------------------------------------------------------------------ disturbance
void Loader::parse_disturbance(const Field& f, Template& t) {
  Plan& plan = t.base.plan;
  const PlantInfo& p = t.plant;
  const double duration = plan.duration_s;
  FieldMap m;
  if (!collect(f, {"load", "flow"}, m)) return;
  // load
  LoadSegment prev;
  if (p.ok) {
    prev.model = p.params.load.model == plant::LoadModel::kEq14 ? LoadModelKind::kEq14 : LoadModelKind::kEq15;
    prev.d = p.params.load.d;
  }
  prev.t_start_s = 0.0;
  std::vector<LoadSegment> segs;
  if (auto it = m.find("load"); it != m.end()) {
    const Field& lf = it->second;
    if (!lf.value.IsSequence()) {
      error(lf, "a list of load segments {t_start_s, model, d1..d5, extra_torque_nm}");
    } else {
      for (std::size_t i = 0; i < lf.value.size(); ++i) {
        Field sf{YAML::Node(), lf.value[i], lf.file, lf.path + "[" + std::to_string(i) + "]"};
        FieldMap sm;
        if (!collect(sf, {"t_start_s", "model", "d1", "d2", "d3", "d4", "d5", "extra_torque_nm"}, sm)) continue;
        LoadSegment s = prev;  // unspecified fields carry over from the previous segment
        if (auto x = sm.find("t_start_s"); x != sm.end()) {
          if (auto v = number(x->second)) {
            s.t_start_s = *v;
            if (duration > 0.0) check_time(x->second, *v, duration, false);
            if (!segs.empty() && !(*v > segs.back().t_start_s))
              error(x->second, "a start time after the previous segment's (" + fmt_double(segs.back().t_start_s) + " s)");
          }
        } else if (!segs.empty()) {
          error(sf, "a 't_start_s:' (required for every segment but the first)", "(missing t_start_s)");
        }
        if (auto x = sm.find("model"); x != sm.end()) {
          if (auto e = enumeration(x->second, {"eq14", "eq15"})) s.model = static_cast<LoadModelKind>(*e);
        }
        for (int d = 0; d < 5; ++d) {
          const std::string key = "d" + std::to_string(d + 1);
          if (auto x = sm.find(key); x != sm.end()) {
            if (auto v = number(x->second)) s.d[static_cast<std::size_t>(d)] = *v;
            if (d >= 2 && s.model == LoadModelKind::kEq14)
              error_node(x->second.key, x->second.file, x->second.path, key,
                         "only d1, d2 with load model eq14 (C_Q = d1 θ + d2 θ³); use model: eq15 for d3..d5");
          }
        }
        if (auto x = sm.find("extra_torque_nm"); x != sm.end()) {
          if (auto v = number(x->second)) s.extra_torque_nm = *v;
        }
        if (segs.empty() && s.t_start_s > 0.0) {
          LoadSegment nominal = prev;
          nominal.t_start_s = 0.0;
          segs.push_back(nominal);
        }
        segs.push_back(s);
        prev = s;
      }
    }
  }
  if (segs.empty()) segs.push_back(prev);
  plan.load = segs;
  // flow
  std::vector<FlowSegment> flows;
  const double U0 = p.ok ? p.params.load.U : 0.0;
  if (auto it = m.find("flow"); it != m.end()) {
    const Field& ff = it->second;
    if (!ff.value.IsSequence()) {
      error(ff, "a list of flow segments {t_start_s, u_mps, ramp_s}");
    } else {
      for (std::size_t i = 0; i < ff.value.size(); ++i) {
        Field sf{YAML::Node(), ff.value[i], ff.file, ff.path + "[" + std::to_string(i) + "]"};
        FieldMap sm;
        if (!collect(sf, {"t_start_s", "u_mps", "ramp_s"}, sm)) continue;
        FlowSegment s;
        if (auto x = sm.find("t_start_s"); x != sm.end()) {
          if (auto v = number(x->second)) {
            s.t_start_s = *v;
            if (duration > 0.0) check_time(x->second, *v, duration, false);
            if (!flows.empty() && !(*v > flows.back().t_start_s))
              error(x->second, "a start time after the previous segment's (" + fmt_double(flows.back().t_start_s) + " s)");
          }
        } else if (!flows.empty()) {
          error(sf, "a 't_start_s:' (required for every segment but the first)", "(missing t_start_s)");
        }
        if (auto x = sm.find("u_mps"); x != sm.end()) {
          if (auto v = non_negative(x->second)) s.u_mps = *v;
        } else {
          error(sf, "a 'u_mps:' (flow speed the segment ramps to)", "(missing u_mps)");
        }
        if (auto x = sm.find("ramp_s"); x != sm.end()) {
          if (auto v = non_negative(x->second)) {
            s.ramp_s = *v;
            if (duration > 0.0 && s.t_start_s + *v > duration + 1e-12)
              error(x->second, "a ramp that ends within the run (t_start_s + ramp_s <= " + fmt_double(duration) + " s)");
          }
        }
        if (flows.empty() && s.t_start_s > 0.0) flows.push_back(FlowSegment{0.0, U0, 0.0});
        flows.push_back(s);
      }
    }
  }
  if (flows.empty()) flows.push_back(FlowSegment{0.0, U0, 0.0});
  plan.flow = flows;
}

// ------------------------------------------------------------------------------------------------ faults
void Loader::parse_sensor_faults(const Field& f, Template& t) {
  if (!f.value.IsSequence()) {
    error(f, "a list of sensor faults {kind, t_start_s, t_end_s, ...}");
    return;
  }
  const std::vector<std::string> kinds{"tach_loss", "tach_stuck", "tach_noise_burst", "pot_stuck", "pot_noise_burst"};
  const std::map<std::string, std::string> value_key{{"tach_stuck", "value_radps"},
                                                     {"tach_noise_burst", "sigma_radps"},
                                                     {"pot_stuck", "value_deg"},
                                                     {"pot_noise_burst", "sigma_deg"}};
  const double duration = t.base.plan.duration_s;
  for (std::size_t i = 0; i < f.value.size(); ++i) {
    Field sf{YAML::Node(), f.value[i], f.file, f.path + "[" + std::to_string(i) + "]"};
    FieldMap m;
    if (!collect(sf, {"kind", "t_start_s", "t_end_s", "value_radps", "sigma_radps", "value_deg", "sigma_deg"}, m))
      continue;
    SensorFault s;
    auto k = m.find("kind");
    if (k == m.end()) {
      error(sf, "a 'kind:' (" + one_of(kinds) + ")", "(missing kind)");
      continue;
    }
    auto e = enumeration(k->second, kinds);
    if (!e) continue;
    const std::string kind = kinds[*e];
    s.kind = static_cast<SensorFaultKind>(*e);
    if (auto x = m.find("t_start_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        s.t_start_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, false);
      }
    } else {
      error(sf, "a 't_start_s:'", "(missing t_start_s)");
    }
    if (auto x = m.find("t_end_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        s.t_end_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, true);
        if (*v <= s.t_start_s) error(x->second, "an end time after t_start_s = " + fmt_double(s.t_start_s) + " s");
      }
    }
    const auto vk = value_key.find(kind);
    for (const auto& [key, fld] : m) {
      if (key == "kind" || key == "t_start_s" || key == "t_end_s") continue;
      if (vk == value_key.end() || key != vk->second)
        error_node(fld.key, fld.file, fld.path, key,
                   "a key of sensor fault '" + kind + "': kind, t_start_s, t_end_s" +
                       (vk == value_key.end() ? std::string() : ", " + vk->second));
    }
    if (vk != value_key.end()) {
      if (auto x = m.find(vk->second); x != m.end()) {
        const bool sigma = vk->second.rfind("sigma", 0) == 0;
        auto v = sigma ? non_negative(x->second) : number(x->second);
        if (v) s.value = vk->second.size() > 4 && vk->second.substr(vk->second.size() - 4) == "_deg" ? *v * kDeg : *v;
      } else {
        error(sf, "a '" + vk->second + ":' for sensor fault '" + kind + "'", "(missing " + vk->second + ")");
      }
    }
    t.base.plan.sensor_faults.push_back(s);
  }
}

void Loader::parse_can_faults(const Field& f, Template& t) {
  if (!f.value.IsSequence()) {
    error(f, "a list of CAN faults {kind, id, node, probability, delay_s, jitter_s, t_start_s, t_end_s}");
    return;
  }
  const std::vector<std::string> kinds{"drop", "delay", "corrupt", "repeat", "stuck", "babble", "bus_off"};
  const double duration = t.base.plan.duration_s;
  for (std::size_t i = 0; i < f.value.size(); ++i) {
    Field cf{YAML::Node(), f.value[i], f.file, f.path + "[" + std::to_string(i) + "]"};
    FieldMap m;
    if (!collect(cf, {"kind", "id", "node", "probability", "delay_s", "jitter_s", "t_start_s", "t_end_s"}, m)) continue;
    CanFault c;
    auto k = m.find("kind");
    if (k == m.end()) {
      error(cf, "a 'kind:' (" + one_of(kinds) + ")", "(missing kind)");
      continue;
    }
    auto e = enumeration(k->second, kinds);
    if (!e) continue;
    c.kind = static_cast<CanFaultKind>(*e);
    const std::string kind = kinds[*e];
    if (auto x = m.find("id"); x != m.end()) {
      if (x->second.value.IsScalar() && (x->second.value.Scalar() == "any" || x->second.value.Scalar() == "all")) {
        c.can_id = kAnyCanId;
      } else if (auto v = unsigned_int(x->second, 0x1FFFFFFFu)) {
        c.can_id = static_cast<std::uint32_t>(*v);
      }
    }
    if (auto x = m.find("node"); x != m.end()) {
      if (auto v = unsigned_int(x->second, 255)) c.node_id = static_cast<std::uint8_t>(*v);
    }
    const bool needs_p = kind == "drop" || kind == "corrupt" || kind == "repeat";
    if (auto x = m.find("probability"); x != m.end()) {
      if (!needs_p)
        error_node(x->second.key, x->second.file, x->second.path, "probability",
                   "no 'probability' for CAN fault '" + kind + "' (only drop, corrupt, repeat)");
      else if (auto v = number_in(x->second, 0.0, true, 1.0, false, "a probability in (0, 1]"))
        c.probability = *v;
    } else if (needs_p) {
      error(cf, "a 'probability:' in (0, 1] for CAN fault '" + kind + "'", "(missing probability)");
    }
    if (auto x = m.find("delay_s"); x != m.end()) {
      if (kind != "delay")
        error_node(x->second.key, x->second.file, x->second.path, "delay_s", "no 'delay_s' except for CAN fault 'delay'");
      else if (auto v = number_in(x->second, 0.0, true, plant::limits::kMaxCanDelay_s, false,
                                  "a delay in (0, " + fmt_double(plant::limits::kMaxCanDelay_s) + "] s"))
        c.delay_s = *v;
    } else if (kind == "delay") {
      error(cf, "a 'delay_s:' > 0 for CAN fault 'delay'", "(missing delay_s)");
    }
    if (auto x = m.find("jitter_s"); x != m.end()) {
      if (kind != "delay")
        error_node(x->second.key, x->second.file, x->second.path, "jitter_s", "no 'jitter_s' except for CAN fault 'delay'");
      else if (auto v = non_negative(x->second)) {
        c.jitter_s = *v;
        if (*v > c.delay_s) error(x->second, "a jitter <= delay_s = " + fmt_double(c.delay_s) + " s");
      }
    }
    if ((kind == "bus_off" || kind == "babble") && c.node_id == 0)
      error(cf, "a 'node:' in 1..255 for CAN fault '" + kind + "' (the node that " +
                    (kind == "bus_off" ? "goes bus-off" : "babbles") + ")",
            m.count("node") ? node_text(m.at("node").value) : "(missing node)");
    if (kind == "stuck" && c.can_id == kAnyCanId)
      error(cf, "an 'id:' for CAN fault 'stuck' (the frame whose payload freezes)", "(missing id)");
    if (auto x = m.find("t_start_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        c.t_start_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, false);
      }
    }
    if (auto x = m.find("t_end_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        c.t_end_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, true);
        if (*v <= c.t_start_s) error(x->second, "an end time after t_start_s = " + fmt_double(c.t_start_s) + " s");
      }
    }
    t.base.plan.can_faults.push_back(c);
  }
}

// ------------------------------------------------------------------------------------------------ criteria
namespace {
void drop_criterion(Criteria& c, const std::string& k) {
  if (k == "rms_fin_error_deg_max") c.rms_fin_error_deg_max.reset();
  else if (k == "peak_fin_error_deg_max") c.peak_fin_error_deg_max.reset();
  else if (k == "saturation_fraction_max") c.saturation_fraction_max.reset();
  else if (k == "deadline_misses_max") c.deadline_misses_max.reset();
  else if (k == "e2e_errors_max") c.e2e_errors_max.reset();
  else if (k == "entered_certificate") c.entered_certificate.reset();
  else c.more.erase(k);
}
}  // namespace

void Loader::parse_criteria(const std::vector<Field>& layers, Template& t) {
  for (const Field& layer : layers) parse_criteria_layer(layer, t.base.criteria);  // outermost first
}

// `criteria_by_target:` {emulator: CRITERIA, external: CRITERIA}: each target's criteria are every `criteria:`
// layer, then every layer's block for that target (outermost first), key by key — a line for the target beats a
// line for every target. The emulator's set becomes the run's `criteria` (the default target).
void Loader::parse_target_criteria(const std::vector<Field>& layers, Template& t) {
  if (layers.empty()) return;
  std::map<std::string, std::vector<Field>> blocks;
  for (const Field& layer : layers) {
    FieldMap m;
    if (!collect(layer, kCriteriaTargets, m)) continue;
    for (auto& [target, f] : m) blocks[target].push_back(std::move(f));
  }
  for (const std::string& target : kCriteriaTargets) {
    Criteria c = t.base.criteria;
    for (const Field& f : blocks[target]) parse_criteria_layer(f, c);
    t.base.criteria_by_target[target] = std::move(c);
  }
  t.base.criteria = t.base.criteria_by_target.at("emulator");
}

// One `criteria:` mapping over `c`, key by key (`KEY: null` drops an inherited criterion).
void Loader::parse_criteria_layer(const Field& layer, Criteria& c) {
  FieldMap m;
  if (!collect(layer, kCriteriaKeys, m)) return;
  for (const auto& [k, f] : m) {
    if (f.value.IsNull() && k != "margin_min") {  // `KEY: null` drops a criterion inherited from the defaults
      drop_criterion(c, k);
    } else if (k == "rms_fin_error_deg_max") {
      if (auto v = positive(f)) c.rms_fin_error_deg_max = *v;
    } else if (k == "peak_fin_error_deg_max") {
      if (auto v = positive(f)) c.peak_fin_error_deg_max = *v;
    } else if (k == "margin_min" && f.value.IsNull()) {
      c.margin_min.reset();
      c.margin_disabled = true;
    } else if (k == "margin_min") {
      c.margin_disabled = false;
      if (auto v = number_in(f, -HUGE_VAL, false, 1.0, true, "a margin < 1 (margin = 1 - sup sqrt(V/c))"))
        c.margin_min = *v;
    } else if (k == "saturation_fraction_max") {
      if (auto v = number_in(f, 0.0, false, 1.0, false, "a fraction in [0, 1]")) c.saturation_fraction_max = *v;
    } else if (k == "deadline_misses_max") {
      if (auto v = unsigned_int(f)) c.deadline_misses_max = *v;
    } else if (k == "e2e_errors_max") {
      if (auto v = unsigned_int(f)) c.e2e_errors_max = *v;
    } else if (k == "entered_certificate") {
      if (auto v = boolean(f)) c.entered_certificate = *v;
    } else if (k == "certified_bound_deg_max") {  // the fin-angle bound the design's certificate must prove
      if (auto v = positive(f)) c.more[k] = *v;
    } else if (k == "can_errors_max" || k == "watchdog_trips_max" || k == "e2e_timeouts_max") {
      if (auto v = unsigned_int(f)) c.more[k] = static_cast<double>(*v);
    } else {
      if (auto v = non_negative(f)) c.more[k] = *v;
    }
  }
}

}  // namespace finhil::bench::detail

namespace finhil::bench {
bool apply_target_criteria(RunSpec& run, const std::string& target_kind) {
  const auto it = run.criteria_by_target.find(target_kind);
  if (it == run.criteria_by_target.end()) return false;
  run.criteria = it->second;
  return true;
}
}  // namespace finhil::bench
