// finhil::plant — the plant card: YAML ⇄ PlantParams, strict validation with messages naming file, key,
// value (and line:col). One table describes every key: its dotted name, type, unit, allowed range.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <vector>

#include "finhil/plant/plant_card.hpp"

namespace finhil::plant {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Kind : std::uint8_t { kDouble, kInt, kBool, kLoadModel, kShaft, kIntegrator };

struct Range {
  double lo;
  bool lo_incl;
  double hi;
  bool hi_incl;
};
constexpr Range rng(double lo, bool lo_incl, double hi, bool hi_incl) { return Range{lo, lo_incl, hi, hi_incl}; }
constexpr Range ANY{-kInf, false, kInf, false};
constexpr Range POS{0.0, false, kInf, false};
constexpr Range NONNEG{0.0, true, kInf, false};

struct Field {
  const char* key;
  Kind kind;
  double& (*d)(PlantParams&);
  int& (*i)(PlantParams&);
  bool& (*b)(PlantParams&);
  Range r;
  const char* unit;
  const char* what;
};

#define FD(KEY, EXPR, RANGE, UNIT, WHAT) \
  Field { KEY, Kind::kDouble, [](PlantParams& p) -> double& { return EXPR; }, nullptr, nullptr, RANGE, UNIT, WHAT }
#define FI(KEY, EXPR, LO, HI, WHAT)                                                                             \
  Field {                                                                                                       \
    KEY, Kind::kInt, nullptr, [](PlantParams& p) -> int& { return EXPR; }, nullptr, rng(LO, true, HI, true), "", \
        WHAT                                                                                                    \
  }
#define FB(KEY, EXPR, WHAT) \
  Field { KEY, Kind::kBool, nullptr, nullptr, [](PlantParams& p) -> bool& { return EXPR; }, ANY, "", WHAT }
#define FE(KEY, KIND, WHAT) \
  Field { KEY, KIND, nullptr, nullptr, nullptr, ANY, "", WHAT }

const std::vector<Field>& fields() {
  static const std::vector<Field> f = {
      FD("R_c", p.R_c, POS, "Ohm", "armature resistance"),
      FD("L", p.L, NONNEG, "H", "armature inductance (0: eq. 12)"),
      FD("K_t", p.K_t, POS, "N*m/A", "torque constant"),
      FD("K_e", p.K_e, POS, "V*s/rad", "back-EMF constant"),
      FD("K_a", p.K_a, POS, "V/V", "amplifier gain, u = K_a u_c"),
      FD("u_c_max", p.u_c_max, POS, "V", "command saturation"),
      FD("V_supply", p.V_supply, POS, "V", "supply limit on u"),
      FD("I_m", p.I_m, POS, "kg*m^2", "motor inertia"),
      FD("I_s1", p.I_s1, NONNEG, "kg*m^2", "gear 1 inertia"),
      FD("I_s2", p.I_s2, NONNEG, "kg*m^2", "gear 2 inertia"),
      FD("I_s3", p.I_s3, NONNEG, "kg*m^2", "gear 3 inertia"),
      FD("I_s4", p.I_s4, NONNEG, "kg*m^2", "gear 4 inertia"),
      FD("I_L", p.I_L, NONNEG, "kg*m^2", "fin inertia"),
      FD("K1", p.K1, POS, "-", "first gear ratio"),
      FD("K2", p.K2, POS, "-", "second gear ratio (theta_L = K1 K2 theta_m)"),
      FD("theta_L_max", p.theta_L_max, rng(0.0, false, std::numbers::pi / 2, true), "rad", "mechanical fin limit"),
      FD("dt", p.dt, rng(0.0, false, 1.0e-3, true), "s", "integration step"),
      FE("integrator", Kind::kIntegrator, "optional, default rk4: rk4 | exponential (docs/plant.md)"),
      FE("load.model", Kind::kLoadModel, "torque-coefficient law: eq14 | eq15"),
      FD("load.d1", p.load.d[0], ANY, "1/rad", "C_Q coefficient d1"),
      FD("load.d2", p.load.d[1], ANY, "1/rad^3 (eq14) or 1/rad^2 (eq15)", "C_Q coefficient d2"),
      FD("load.d3", p.load.d[2], ANY, "s/rad", "C_Q coefficient d3 (eq15)"),
      FD("load.d4", p.load.d[3], ANY, "s^2/rad^2", "C_Q coefficient d4 (eq15)"),
      FD("load.d5", p.load.d[4], ANY, "-", "C_Q coefficient d5 (eq15)"),
      FD("load.rho_f", p.load.rho_f, POS, "kg/m^3", "fluid density"),
      FD("load.A_R", p.load.A_R, POS, "m^2", "fin area"),
      FD("load.U", p.load.U, NONNEG, "m/s", "nominal flow speed"),
      FD("box.d1_min", p.box.d_min[0], ANY, "1/rad", "uncertainty box"),
      FD("box.d1_max", p.box.d_max[0], ANY, "1/rad", "uncertainty box"),
      FD("box.d2_min", p.box.d_min[1], ANY, "", "uncertainty box"),
      FD("box.d2_max", p.box.d_max[1], ANY, "", "uncertainty box"),
      FD("box.d3_min", p.box.d_min[2], ANY, "s/rad", "uncertainty box"),
      FD("box.d3_max", p.box.d_max[2], ANY, "s/rad", "uncertainty box"),
      FD("box.d4_min", p.box.d_min[3], ANY, "s^2/rad^2", "uncertainty box"),
      FD("box.d4_max", p.box.d_max[3], ANY, "s^2/rad^2", "uncertainty box"),
      FD("box.d5_min", p.box.d_min[4], ANY, "-", "uncertainty box"),
      FD("box.d5_max", p.box.d_max[4], ANY, "-", "uncertainty box"),
      FD("box.U_min", p.box.U_min, NONNEG, "m/s", "uncertainty box, flow speed"),
      FD("box.U_max", p.box.U_max, NONNEG, "m/s", "uncertainty box, flow speed"),
      FE("pot.shaft", Kind::kShaft, "measured shaft: fin | motor"),
      FD("pot.range_min", p.pot.range_min, ANY, "rad", "angle at count 0"),
      FD("pot.range_max", p.pot.range_max, ANY, "rad", "angle at full scale"),
      FI("pot.adc_bits", p.pot.adc_bits, 1, 24, "ADC resolution"),
      FD("pot.offset", p.pot.offset, ANY, "rad", "offset error"),
      FD("pot.gain_error", p.pot.gain_error, rng(-1.0, false, 1.0, false), "-", "relative gain error"),
      FD("pot.noise_sigma", p.pot.noise_sigma, NONNEG, "rad", "white noise sigma"),
      FD("pot.rate_hz", p.pot.rate_hz, POS, "Hz", "sampling rate"),
      FB("tach.present", p.tach.present, "tachometer fitted"),
      FD("tach.volts_per_krpm", p.tach.volts_per_krpm, POS, "V/krpm", "tachometer constant"),
      FD("tach.v_range", p.tach.v_range, POS, "V", "ADC full scale (+-)"),
      FI("tach.adc_bits", p.tach.adc_bits, 1, 24, "ADC resolution (signed)"),
      FD("tach.noise_sigma", p.tach.noise_sigma, NONNEG, "V", "white noise sigma"),
      FD("tach.ripple_amplitude", p.tach.ripple_amplitude, NONNEG, "V", "commutator ripple amplitude"),
      FD("tach.ripple_per_rev", p.tach.ripple_per_rev, NONNEG, "1/rev", "ripple cycles per motor revolution"),
      FD("tach.rate_hz", p.tach.rate_hz, POS, "Hz", "sampling rate"),
      FD("extras.viscous_friction", p.extras.viscous_friction, NONNEG, "N*m*s/rad", "viscous friction (motor)"),
      FD("extras.coulomb_friction", p.extras.coulomb_friction, NONNEG, "N*m", "Coulomb friction (motor)"),
      FD("extras.coulomb_velocity_scale", p.extras.coulomb_velocity_scale, POS, "rad/s",
         "tanh smoothing speed of Coulomb friction"),
      FD("extras.backlash", p.extras.backlash, rng(0.0, true, 0.2, true), "rad", "total gear backlash at the fin"),
      FD("extras.backlash_stiffness", p.extras.backlash_stiffness, POS, "N*m/rad", "gear mesh stiffness (fin)"),
      FD("extras.backlash_damping", p.extras.backlash_damping, NONNEG, "N*m*s/rad", "gear mesh damping (fin)"),
      FB("extras.end_stops", p.extras.end_stops, "mechanical stops at +-theta_L_max"),
      FD("extras.end_stop_stiffness", p.extras.end_stop_stiffness, POS, "N*m/rad", "end-stop stiffness (fin)"),
      FD("extras.end_stop_damping", p.extras.end_stop_damping, NONNEG, "N*m*s/rad", "end-stop damping (fin)"),
      FD("extras.amplifier_lag_tau", p.extras.amplifier_lag_tau, rng(0.0, true, 1.0, true), "s",
         "amplifier first-order lag (0: off)"),
  };
  return f;
}

#undef FD
#undef FI
#undef FB
#undef FE

const std::vector<std::string>& sections() {
  static const std::vector<std::string> s = {"load", "box", "pot", "tach", "extras"};
  return s;
}

const Field* find_field(const std::string& key) {
  for (const auto& f : fields())
    if (key == f.key) return &f;
  return nullptr;
}

std::string fmt(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string where(const std::string& origin, const std::optional<YAML::Mark>& m) {
  if (m && m->line >= 0) return origin + ":" + std::to_string(m->line + 1) + ":" + std::to_string(m->column + 1);
  return origin;
}

[[noreturn]] void fail(const std::string& origin, const std::optional<YAML::Mark>& m, const std::string& msg) {
  throw PlantCardError(where(origin, m) + ": " + msg);
}


std::string suggestion(const std::string& key) {
  std::string best;
  std::size_t best_d = 3;  // suggest only close matches
  for (const auto& f : fields()) {
    const std::size_t d = edit_distance(key, f.key);
    if (d < best_d) {
      best_d = d;
      best = f.key;
    }
  }
  return best.empty() ? std::string{} : " (did you mean '" + best + "'?)";
}

std::string range_text(const Field& f) {
  std::string lo = f.r.lo == -kInf ? "" : (f.r.lo_incl ? ">= " : "> ") + fmt(f.r.lo);
  std::string hi = f.r.hi == kInf ? "" : (f.r.hi_incl ? "<= " : "< ") + fmt(f.r.hi);
  std::string r = lo.empty() ? hi : (hi.empty() ? lo : lo + " and " + hi);
  if (r.empty()) r = "finite";
  if (f.unit && *f.unit && std::string(f.unit) != "-") r += " [" + std::string(f.unit) + "]";
  return r;
}

// Reads one value into p; the node must be a scalar of the field's type.
void assign(PlantParams& p, const Field& f, const YAML::Node& n, const std::string& origin,
            const std::optional<YAML::Mark>& m, const std::string& shown_key) {
  if (!n.IsScalar()) {
    fail(origin, m, "key '" + shown_key + "': expected a scalar, got a " + (n.IsSequence() ? "sequence" : n.IsMap() ? "map" : "null"));
  }
  const std::string text = n.Scalar();
  const std::string head = "key '" + shown_key + "': value '" + text + "': ";
  try {
    switch (f.kind) {
      case Kind::kDouble: {
        const double v = n.as<double>();
        if (!std::isfinite(v)) fail(origin, m, head + "must be finite");
        f.d(p) = v;
        break;
      }
      case Kind::kInt: {
        // Reject "12.5" and "12.0": an integer key takes an integer literal.
        const long long v = n.as<long long>();
        if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
          fail(origin, m, head + "integer out of range");
        f.i(p) = static_cast<int>(v);
        break;
      }
      case Kind::kBool:
        f.b(p) = n.as<bool>();
        break;
      case Kind::kLoadModel:
        if (text == "eq14") {
          p.load.model = LoadModel::kEq14;
        } else if (text == "eq15") {
          p.load.model = LoadModel::kEq15;
        } else {
          fail(origin, m, head + "expected one of: eq14, eq15");
        }
        break;
      case Kind::kIntegrator:
        if (text == "rk4") {
          p.integrator = Integrator::kRk4;
        } else if (text == "exponential") {
          p.integrator = Integrator::kExponential;
        } else {
          fail(origin, m, head + "expected one of: rk4, exponential");
        }
        break;
      case Kind::kShaft:
        if (text == "fin") {
          p.pot.shaft = PotentiometerParams::Shaft::kFin;
        } else if (text == "motor") {
          p.pot.shaft = PotentiometerParams::Shaft::kMotor;
        } else {
          fail(origin, m, head + "expected one of: fin, motor");
        }
        break;
    }
  } catch (const YAML::BadConversion&) {
    const char* want = f.kind == Kind::kDouble ? "expected a number" : f.kind == Kind::kInt ? "expected an integer" : "expected true or false";
    fail(origin, m, head + want + (f.kind == Kind::kDouble ? std::string(" [") + f.unit + "]" : std::string{}));
  }
}

using MarkMap = std::map<std::string, YAML::Mark>;

std::optional<YAML::Mark> mark_of(const MarkMap* marks, const std::string& key) {
  if (!marks) return std::nullopt;
  auto it = marks->find(key);
  if (it == marks->end()) return std::nullopt;
  return it->second;
}

std::string value_text(PlantParams& p, const Field& f) {
  switch (f.kind) {
    case Kind::kDouble: return fmt(f.d(p));
    case Kind::kInt: return std::to_string(f.i(p));
    case Kind::kBool: return f.b(p) ? "true" : "false";
    case Kind::kLoadModel: return p.load.model == LoadModel::kEq14 ? "eq14" : "eq15";
    case Kind::kShaft: return p.pot.shaft == PotentiometerParams::Shaft::kFin ? "fin" : "motor";
    case Kind::kIntegrator: return p.integrator == Integrator::kRk4 ? "rk4" : "exponential";
  }
  return {};
}

void check_all(const PlantParams& pc, const std::string& origin, const MarkMap* marks) {
  PlantParams p = pc;  // accessors take non-const refs
  auto bad = [&](const std::string& key, const std::string& value, const std::string& why) {
    fail(origin, mark_of(marks, key), "key '" + key + "': value '" + value + "': " + why);
  };
  for (const auto& f : fields()) {
    double v = 0.0;
    if (f.kind == Kind::kDouble) {
      v = f.d(p);
    } else if (f.kind == Kind::kInt) {
      v = f.i(p);
    } else {
      continue;
    }
    const bool ok = std::isfinite(v) && (f.r.lo_incl ? v >= f.r.lo : v > f.r.lo) && (f.r.hi_incl ? v <= f.r.hi : v < f.r.hi);
    if (!ok) bad(f.key, value_text(p, f), "out of range: must be " + range_text(f));
  }
  // Cross-field checks.
  for (int i = 0; i < 5; ++i) {
    const std::string k = "box.d" + std::to_string(i + 1);
    const auto ui = static_cast<std::size_t>(i);
    if (p.box.d_min[ui] > p.box.d_max[ui])
      bad(k + "_min", fmt(p.box.d_min[ui]), "greater than " + k + "_max = " + fmt(p.box.d_max[ui]));
  }
  if (p.box.U_min > p.box.U_max) bad("box.U_min", fmt(p.box.U_min), "greater than box.U_max = " + fmt(p.box.U_max));
  if (!(p.pot.range_min < p.pot.range_max))
    bad("pot.range_max", fmt(p.pot.range_max), "must be greater than pot.range_min = " + fmt(p.pot.range_min));

  // RK4 stability / resolution of the fastest modes at the chosen dt (docs/plant.md, "Choice of dt").
  const double dt = p.dt;
  const double g = p.gear();
  const double I_eq = p.I_eq();
  const double I_ms = p.I_m + p.I_s1 + (p.I_s2 + p.I_s3) * p.K1 * p.K1;
  const double I_fin = p.I_s4 + p.I_L;
  const bool backlash = p.extras.backlash > 0.0;
  const double I_motor = backlash ? I_ms : I_eq;  // inertia the motor-shaft torques act on
  if (p.L > 0.0 && dt * p.R_c / p.L > 1.0)
    bad("dt", fmt(dt), "too large for the electrical time constant L/R_c = " + fmt(p.L / p.R_c) +
                           " s (need dt <= L/R_c; use <= L/(10 R_c) for accuracy)");
  if (p.extras.viscous_friction * dt / I_motor > 2.0)
    bad("extras.viscous_friction", fmt(p.extras.viscous_friction),
        "too large for dt = " + fmt(dt) + " s (needs b_v dt / I <= 2)");
  if (p.extras.coulomb_friction > 0.0 &&
      p.extras.coulomb_friction / p.extras.coulomb_velocity_scale * dt / I_motor > 2.0)
    bad("extras.coulomb_velocity_scale", fmt(p.extras.coulomb_velocity_scale),
        "too small for dt = " + fmt(dt) + " s (needs T_c dt / (omega_s I) <= 2, i.e. omega_s >= " +
            fmt(p.extras.coulomb_friction * dt / (2.0 * I_motor)) + " rad/s)");
  if (p.extras.amplifier_lag_tau > 0.0 && dt / p.extras.amplifier_lag_tau > 2.0)
    bad("extras.amplifier_lag_tau", fmt(p.extras.amplifier_lag_tau), "shorter than dt/2 = " + fmt(dt / 2.0) + " s");
  if (backlash) {
    if (!(I_fin > 0.0)) bad("I_L", fmt(p.I_L), "the backlash model needs a fin-side inertia I_s4 + I_L > 0");
    const double inv_m = g * g / I_ms + 1.0 / I_fin;
    const double w = std::sqrt(p.extras.backlash_stiffness * inv_m);
    if (w * dt > 1.0)
      bad("extras.backlash_stiffness", fmt(p.extras.backlash_stiffness),
          "too stiff for dt = " + fmt(dt) + " s (mesh frequency " + fmt(w) + " rad/s; needs omega dt <= 1)");
    if (p.extras.backlash_damping * inv_m * dt > 2.0)
      bad("extras.backlash_damping", fmt(p.extras.backlash_damping), "too large for dt = " + fmt(dt) + " s");
  }
  if (p.extras.end_stops) {
    const double I_stop = backlash ? I_fin : I_eq / (g * g);  // inertia seen at the fin
    const double w = std::sqrt(p.extras.end_stop_stiffness / I_stop);
    if (w * dt > 1.0)
      bad("extras.end_stop_stiffness", fmt(p.extras.end_stop_stiffness),
          "too stiff for dt = " + fmt(dt) + " s (contact frequency " + fmt(w) + " rad/s; needs omega dt <= 1)");
    if (p.extras.end_stop_damping / I_stop * dt > 2.0)
      bad("extras.end_stop_damping", fmt(p.extras.end_stop_damping), "too large for dt = " + fmt(dt) + " s");
  }
}

// Flattens the document into dotted leaf keys; rejects unknown keys and sections.
void flatten(const YAML::Node& root, const std::string& origin, std::map<std::string, YAML::Node>& leaves,
             MarkMap& marks) {
  if (!root.IsMap()) fail(origin, root.Mark(), "a plant card must be a YAML map of keys");
  for (auto it = root.begin(); it != root.end(); ++it) {
    if (!it->first.IsScalar()) fail(origin, it->first.Mark(), "a key must be a name, not a list or map");
    const std::string key = it->first.Scalar();
    const YAML::Mark km = it->first.Mark();
    if (key == "description") {  // free text, optional
      if (it->second.IsScalar() && it->second.Scalar().find('\0') != std::string::npos)
        fail(origin, it->second.Mark(), "key 'description': expected a text without NUL bytes");
      continue;
    }
    const bool is_section = std::find(sections().begin(), sections().end(), key) != sections().end();
    if (is_section) {
      if (!it->second.IsMap()) fail(origin, km, "key '" + key + "': expected a map (section)");
      for (auto jt = it->second.begin(); jt != it->second.end(); ++jt) {
        if (!jt->first.IsScalar()) fail(origin, jt->first.Mark(), "key '" + key + "': a key must be a name");
        const std::string sub = key + "." + jt->first.Scalar();
        const YAML::Mark sm = jt->first.Mark();
        if (!find_field(sub)) fail(origin, sm, "unknown key '" + sub + "'" + suggestion(sub));
        if (leaves.count(sub)) fail(origin, sm, "duplicate key '" + sub + "'");
        leaves[sub] = jt->second;
        marks[sub] = jt->second.Mark();
      }
    } else {
      if (!find_field(key) || std::string(key).find('.') != std::string::npos)
        fail(origin, km, "unknown key '" + key + "'" + suggestion(key));
      if (leaves.count(key)) fail(origin, km, "duplicate key '" + key + "'");
      leaves[key] = it->second;
      marks[key] = it->second.Mark();
    }
  }
}

}  // namespace

PlantParams parse_plant_card(const std::string& yaml_text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    fail(origin, e.mark, "YAML syntax error: " + e.msg);
  }
  std::map<std::string, YAML::Node> leaves;
  MarkMap marks;
  flatten(root, origin, leaves, marks);
  PlantParams p;
  for (const auto& f : fields()) {
    auto it = leaves.find(f.key);
    if (it == leaves.end() && f.kind == Kind::kIntegrator) continue;  // optional: default rk4
    if (it == leaves.end()) {
      fail(origin, std::nullopt, std::string("missing key '") + f.key + "' (" + f.what +
                                     (f.kind == Kind::kDouble ? std::string(", ") + range_text(f) : std::string{}) + ")");
    }
    assign(p, f, it->second, origin, marks[f.key], f.key);
  }
  check_all(p, origin, &marks);
  return p;
}

PlantParams load_plant_card(const std::string& path) {
  // Only a regular file of at most 64 MiB is read (a FIFO would block, a device never end).
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw PlantCardError(path + ": cannot open the plant card (" + (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file") + ")");
  if (std::filesystem::file_size(path, ec) > (64u << 20))
    throw PlantCardError(path + ": the plant card is larger than 64 MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PlantCardError(path + ": cannot open the plant card");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_plant_card(ss.str(), path);
}

void apply_overrides(PlantParams& p, const std::map<std::string, std::string>& overrides, const std::string& origin) {
  PlantParams q = p;
  for (const auto& [key, value] : overrides) {
    const Field* f = find_field(key);
    if (!f) throw PlantCardError(origin + ": override '" + key + "=" + value + "': unknown key '" + key + "'" + suggestion(key));
    YAML::Node n;
    try {
      n = YAML::Load(value);
    } catch (const YAML::Exception&) {
      n = YAML::Node(value);
    }
    if (!n.IsScalar()) n = YAML::Node(value);
    assign(q, *f, n, origin + ": override '" + key + "=" + value + "'", std::nullopt, key);
  }
  check_all(q, origin, nullptr);
  p = q;
}

void validate(const PlantParams& p, const std::string& origin) { check_all(p, origin, nullptr); }

std::string to_yaml(const PlantParams& pc) {
  PlantParams p = pc;
  std::ostringstream os;
  os << "# finhil plant card (SI units; one key per symbol of the paper, eqs. (2)-(15))\n";
  std::string section;
  for (const auto& f : fields()) {
    const std::string key = f.key;
    const auto dot = key.find('.');
    const std::string sec = dot == std::string::npos ? "" : key.substr(0, dot);
    const std::string leaf = dot == std::string::npos ? key : key.substr(dot + 1);
    if (sec != section) {
      os << sec << ":\n";
      section = sec;
    }
    os << (sec.empty() ? "" : "  ") << leaf << ": " << value_text(p, f);
    os << "  # " << f.what;
    if (f.unit && *f.unit && std::string(f.unit) != "-") os << " [" << f.unit << "]";
    os << "\n";
  }
  return os.str();
}

}  // namespace finhil::plant
