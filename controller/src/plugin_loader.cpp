// The plugin loader (docs/controller-plugins.md): dlopen + the checks, the PluginController wrapper, and
// design.json of a plugin run. I/O lives here (dlopen), not in the pure controller sources.
#include "finhil/controller/plugin.hpp"

#include <dlfcn.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <system_error>
#include <vector>

#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::controller {

class PluginLibrary {
 public:
  PluginLibrary(void* dl, const finhil_plugin_table* table, std::string path)
      : dl_(dl), table_(table), path_(std::move(path)) {}
  ~PluginLibrary() {
    if (dl_ != nullptr) dlclose(dl_);
  }
  PluginLibrary(const PluginLibrary&) = delete;
  PluginLibrary& operator=(const PluginLibrary&) = delete;
  [[nodiscard]] const finhil_plugin_table* table() const noexcept { return table_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  void* dl_;
  const finhil_plugin_table* table_;
  std::string path_;
};

namespace {

using nlohmann::json;
constexpr double kR2D = 180.0 / 3.14159265358979323846;

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw PluginError("controller plugin '" + path + "': " + why);
}

std::shared_ptr<PluginLibrary> open_library(const std::string& given) {
  if (given.empty()) throw PluginError("controller plugin: parameter 'library' is empty (give the path of the .so)");
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::absolute(given, ec);
  const std::string path = ec ? given : p.string();
  if (!std::filesystem::exists(p, ec)) fail(path, "no such file");
  if (!std::filesystem::is_regular_file(p, ec)) fail(path, "not a regular file");
  dlerror();
  void* dl = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (dl == nullptr) {
    const char* e = dlerror();
    fail(path, std::string("not a loadable shared library (dlopen: ") + (e != nullptr ? e : "unknown error") + ")");
  }
  dlerror();
  void* sym = dlsym(dl, FINHIL_PLUGIN_ENTRY_SYMBOL);
  if (sym == nullptr) {
    dlclose(dl);
    fail(path, std::string("not a finhil plugin (no exported symbol '") + FINHIL_PLUGIN_ENTRY_SYMBOL +
                   "'; define it with FINHIL_PLUGIN_EXPORT in an extern \"C\" block, see plugin_abi.h)");
  }
  finhil_plugin_entry_fn entry = nullptr;
  static_assert(sizeof(entry) == sizeof(sym));
  std::memcpy(&entry, &sym, sizeof(entry));
  const finhil_plugin_table* t = entry();
  auto lib = std::make_shared<PluginLibrary>(dl, t, path);  // closes dl on every error below
  if (t == nullptr) fail(path, std::string(FINHIL_PLUGIN_ENTRY_SYMBOL) + "() returned NULL (no plugin table)");
  if (t->abi_version != FINHIL_PLUGIN_ABI_VERSION)
    fail(path, "ABI version mismatch: the plugin was built for finhil plugin ABI " + std::to_string(t->abi_version) +
                   ", this finhil speaks ABI " + std::to_string(FINHIL_PLUGIN_ABI_VERSION) +
                   " (rebuild the plugin against this finhil's plugin_abi.h)");
  const auto need = [&](bool present, const char* what) {
    if (!present) fail(path, std::string("plugin table has no function pointer '") + what + "' (required)");
  };
  need(t->name != nullptr && t->name[0] != '\0', "name");
  need(t->create != nullptr, "create");
  need(t->update != nullptr, "update");
  need(t->reset != nullptr, "reset");
  need(t->destroy != nullptr, "destroy");
  return lib;
}

finhil_reference_def to_def(const Reference& r) {
  finhil_reference_def d{};
  d.kind = static_cast<std::int32_t>(r.kind);  // same order as finhil_reference_kind
  d.axis_fin = r.axis == RefAxis::kFin ? 1 : 0;
  d.amplitude_rad = r.amplitude_rad;
  d.offset_rad = r.offset_rad;
  d.frequency_hz = r.frequency_hz;
  d.frequency_end_hz = r.frequency_end_hz;
  d.phase_rad = r.phase_rad;
  d.t_start_s = r.t_start_s;
  d.ramp_s = r.ramp_s;
  d.hold_s = r.hold_s;
  d.sweep_s = r.sweep_s;
  d.table_t_s = r.table_t_s.empty() ? nullptr : r.table_t_s.data();
  d.table_value_rad = r.table_value_rad.empty() ? nullptr : r.table_value_rad.data();
  d.n_table = std::min(r.table_t_s.size(), r.table_value_rad.size());
  return d;
}
static_assert(static_cast<int>(RefKind::kTable) == FINHIL_REF_TABLE && static_cast<int>(RefKind::kSine) == FINHIL_REF_SINE);

void validate_certificate(const std::string& path, const finhil_certificate& c) {
  const auto bad = [&](const std::string& why) { fail(path, "declared certificate: " + why); };
  if (c.form == FINHIL_CERT_ELLIPSOID) {
    const double m11 = c.M[0][0], m12 = c.M[0][1], m21 = c.M[1][0], m22 = c.M[1][1];
    if (!(std::isfinite(m11) && std::isfinite(m12) && std::isfinite(m21) && std::isfinite(m22)))
      bad("M has a non-finite entry");
    if (std::fabs(m12 - m21) > 1e-9 * std::max({std::fabs(m11), std::fabs(m12), std::fabs(m22)})) bad("M is not symmetric");
    if (!(m11 > 0 && m11 * m22 - m12 * m21 > 0)) bad("M is not positive definite");
    if (!(std::isfinite(c.c) && c.c > 0)) bad("c = " + std::to_string(c.c) + " must be > 0");
  } else if (c.form == FINHIL_CERT_FIN_BOUND) {
    if (!(std::isfinite(c.fin_bound_deg) && c.fin_bound_deg > 0))
      bad("fin_bound_deg = " + std::to_string(c.fin_bound_deg) + " must be > 0");
  } else {
    bad("form = " + std::to_string(c.form) + " (expected FINHIL_CERT_ELLIPSOID = 1 or FINHIL_CERT_FIN_BOUND = 2)");
  }
}

json stated(double v) { return std::isfinite(v) && v >= 0 ? json(v) : json(nullptr); }

}  // namespace

// ---- PluginController ---------------------------------------------------------------------------------------

PluginController::PluginController(std::shared_ptr<PluginLibrary> lib, void* handle, const finhil_plugin_info& info,
                                   Design d, std::string library_path)
    : Controller(std::move(d)),
      lib_(std::move(lib)),
      table_(lib_->table()),
      handle_(handle),
      info_(info),
      plugin_name_(table_->name),
      library_path_(std::move(library_path)) {}

PluginController::~PluginController() {
  if (handle_ != nullptr) table_->destroy(handle_);
}

Command PluginController::update(const Measurement& m, const RefSample& ref) noexcept {
  const finhil_measurement in{m.t, m.theta_m, m.omega_m, static_cast<std::uint8_t>(m.theta_m_valid ? 1 : 0),
                              static_cast<std::uint8_t>(m.omega_m_valid ? 1 : 0), {}};
  const finhil_reference r{ref.x1, ref.x2, ref.x2_dot};
  finhil_command out{};
  const int code = table_->update(handle_, &in, &r, &out);
  Command c;
  const double umax = design_.u_c_max;
  if (code < 0 || !std::isfinite(out.u_c_V)) {  // no valid command: 0 V this cycle (the bench does not trust it)
    ++error_cycles_;
    c.u_c = 0.0;
    c.u_unsat = 0.0;
    c.result = ControlResult::kOk;
    return c;
  }
  c.u_c = out.u_c_V;
  c.xhat1 = out.xhat1_rad;
  c.xhat2 = out.xhat2_radps;
  c.mu = out.mu;
  c.p = out.p_V;
  c.rho = out.rho_V;
  c.u_unsat = out.u_unsat_V;
  switch (code) {
    case FINHIL_PLUGIN_SATURATED: c.result = ControlResult::kSaturated; break;
    case FINHIL_PLUGIN_STALE_ANGLE: c.result = ControlResult::kStaleAngle; break;
    case FINHIL_PLUGIN_NO_VELOCITY: c.result = ControlResult::kNoVelocity; break;
    default: c.result = ControlResult::kOk; break;
  }
  if (umax > 0 && std::fabs(c.u_c) > umax) {  // the bench clips whatever the plugin says
    c.u_c = std::copysign(umax, c.u_c);
    c.result = ControlResult::kSaturated;
  }
  return c;
}

void PluginController::reset(double theta_m0, double omega_m0) noexcept { table_->reset(handle_, theta_m0, omega_m0); }

// ---- loading --------------------------------------------------------------------------------------------------

PluginLibraryInfo check_plugin_library(const std::string& path) {
  const auto lib = open_library(path);
  return {lib->table()->name, lib->table()->certificate != nullptr};
}

std::unique_ptr<PluginController> load_plugin(const ParamMap& params, const plant::PlantParams& plant,
                                              const std::string& plant_card_yaml, double control_period,
                                              const std::optional<Reference>& reference) {
  const auto it = params.find(kPluginLibraryParam);
  if (it == params.end())
    throw DesignError(std::string("plugin: parameter '") + kPluginLibraryParam +
                      "' missing (give library=PATH of the controller plugin's shared library)");
  if (!(control_period > 0.0) || !std::isfinite(control_period))
    throw DesignError("plugin: control period '" + std::to_string(control_period) + "' must be > 0");
  auto lib = open_library(it->second);
  const finhil_plugin_table* t = lib->table();
  const std::string& path = lib->path();

  finhil_plant_summary ps{};
  ps.I_eq = plant.I_eq();
  ps.a1 = plant.a1();
  ps.b1 = plant.b1();
  ps.c1 = plant.c1();
  ps.gear = plant.gear();
  ps.u_c_max = plant.u_c_max;
  const double per_motor = plant::pot_to_motor(plant);
  ps.pot_lsb_motor_rad = plant::pot_lsb(plant.pot) * per_motor;
  ps.has_tachometer = plant.tach.present ? 1 : 0;
  ps.tach_lsb_radps = plant.tach.present ? plant::tach_lsb_omega(plant.tach) : 0.0;
  ps.plant_card_yaml = plant_card_yaml.empty() ? nullptr : plant_card_yaml.c_str();

  std::vector<finhil_param> kv;
  kv.reserve(params.size());
  for (const auto& [k, v] : params) kv.push_back({k.c_str(), v.c_str()});
  std::optional<finhil_reference_def> rd;
  if (reference) rd = to_def(*reference);

  finhil_plugin_create_args args{};
  args.abi_version = FINHIL_PLUGIN_ABI_VERSION;
  args.control_period_s = control_period;
  args.params = kv.data();
  args.n_params = kv.size();
  args.plant = &ps;
  args.reference = rd ? &*rd : nullptr;

  void* handle = nullptr;
  finhil_plugin_info info{};
  std::vector<char> err(FINHIL_PLUGIN_ERROR_SIZE, '\0');
  const int rc = t->create(&args, &handle, &info, err.data(), err.size());
  err.back() = '\0';
  if (rc != 0) {
    const std::string msg = err[0] != '\0' ? std::string(err.data()) : "(no message)";
    fail(path, std::string("create() of plugin '") + t->name + "' failed: " + msg);
  }
  if (handle == nullptr) fail(path, std::string("create() of plugin '") + t->name + "' returned 0 but no handle");

  Design d;
  d.controller = kPluginControllerName;
  d.kind = ControllerKind::kPid;  // unused for a plugin (no built-in law); certificate kind stays none
  d.control_period = control_period;
  d.params = params;
  d.I_eq = ps.I_eq;
  d.a1 = ps.a1;
  d.b1 = ps.b1;
  d.c1 = ps.c1;
  d.gear = ps.gear;
  d.u_c_max = ps.u_c_max;
  d.A << 0.0, 1.0, 0.0, d.a1;
  d.B << 0.0, d.b1;
  d.uses_tachometer = info.uses_tachometer != 0;
  d.certificate = CertificateKind::kNone;
  d.certificate_note = "controller plugin: no derived certificate";
  auto ctl = std::make_unique<PluginController>(lib, handle, info, std::move(d), path);
  if (t->certificate != nullptr) {
    finhil_certificate c{};
    // "not stated" unless the plugin says otherwise
    c.entry_time_s = c.T_s = c.rho_max_V = c.delta_rho_V = c.u_c_max_V = -1.0;
    c.quant_theta_m_rad = c.quant_omega_m_radps = c.noise_theta_m_rad = c.noise_omega_m_radps = -1.0;
    if (t->certificate(handle, &c) == 1) {
      c.note[FINHIL_PLUGIN_NOTE_SIZE - 1] = '\0';
      validate_certificate(path, c);
      ctl->cert_ = c;
    }
  }
  return ctl;
}

// ---- design.json ------------------------------------------------------------------------------------------------

namespace {

json declared_certificate_json(const PluginController& p, const finhil_certificate& c) {
  const Design& d = p.design();
  double M[2][2] = {{c.M[0][0], c.M[0][1]}, {c.M[1][0], c.M[1][1]}};
  double lvl = c.c;
  std::string method = "declared_ellipsoid";
  if (c.form == FINHIL_CERT_FIN_BOUND) {
    const double b = c.fin_bound_deg / kR2D / d.gear;  // motor-side angle bound [rad]
    M[0][0] = 1.0 / (b * b);
    M[0][1] = M[1][0] = 0.0;
    M[1][1] = 1e-12 / (b * b);  // the speed error is (practically) unconstrained
    lvl = 1.0;
    method = "declared_fin_bound";
  }
  const double det = M[0][0] * M[1][1] - M[0][1] * M[1][0];
  const double bound_motor_rad = std::sqrt(lvl * M[1][1] / det);
  const double bound_speed = std::sqrt(lvl * M[0][0] / det);
  json j{{"kind", "sampled_ellipsoid"},
         {"origin", "declared"},
         {"method", method},
         {"note", std::string(c.note[0] != '\0' ? c.note : "declared by the plugin's owner") +
                      " (declared by plugin '" + p.plugin_name() + "', not derived by finhil)"},
         {"state", {"theta_m_err_rad", "omega_m_err_radps"}},
         {"M", {{M[0][0], M[0][1]}, {M[1][0], M[1][1]}}},
         {"c", lvl},
         {"bound_motor_deg", bound_motor_rad * kR2D},
         {"bound_fin_deg", bound_motor_rad * kR2D * d.gear},
         {"bound_velocity_radps", bound_speed},
         {"entry_time_s", stated(c.entry_time_s)}};
  if (c.form == FINHIL_CERT_FIN_BOUND) j["declared_fin_bound_deg"] = c.fin_bound_deg;
  json a{{"T_s", stated(c.T_s)},
         {"rho_max", stated(c.rho_max_V)},
         {"delta_rho", stated(c.delta_rho_V)},
         {"u_c_max_V", c.u_c_max_V >= 0 ? c.u_c_max_V : d.u_c_max},
         {"saturation_free", c.saturation_free != 0},
         {"no_can_loss", c.no_can_loss != 0},
         {"no_stale_samples", c.no_stale_samples != 0}};
  if (c.quant_theta_m_rad >= 0 || c.quant_omega_m_radps >= 0)
    a["quantisation"] = {{"theta_m_rad", stated(c.quant_theta_m_rad)}, {"omega_m_radps", stated(c.quant_omega_m_radps)}};
  if (c.noise_theta_m_rad >= 0 || c.noise_omega_m_radps >= 0)
    a["noise_bound"] = {{"theta_m_rad", stated(c.noise_theta_m_rad)}, {"omega_m_radps", stated(c.noise_omega_m_radps)}};
  if (c.has_box != 0) {
    json b;
    for (int i = 0; i < 5; ++i) {
      b["d" + std::to_string(i + 1) + "_min"] = c.box_d_min[i];
      b["d" + std::to_string(i + 1) + "_max"] = c.box_d_max[i];
    }
    b["U_min"] = c.box_U_min;
    b["U_max"] = c.box_U_max;
    a["box"] = b;
  }
  j["assumptions"] = a;
  return j;
}

}  // namespace

std::string plugin_design_json(const PluginController& p, int indent) {
  const Design& d = p.design();
  json j;
  j["controller"] = kPluginControllerName;
  j["kind"] = "plugin";
  j["plugin"] = {{"name", p.plugin_name()}, {"library", p.library_path()}, {"abi_version", FINHIL_PLUGIN_ABI_VERSION},
                 {"reports_rho", p.reports_rho()}};
  j["control_period_s"] = d.control_period;
  j["plant"] = {{"I_eq", d.I_eq}, {"a1", d.a1}, {"b1", d.b1}, {"c1", d.c1}, {"gear", d.gear}, {"u_c_max", d.u_c_max}};
  j["params"] = d.params;
  j["uses_tachometer"] = d.uses_tachometer;
  if (const auto& c = p.declared_certificate())
    j["certificate"] = declared_certificate_json(p, *c);
  else
    j["certificate"] = {{"kind", "none"},
                        {"note", "controller plugin '" + p.plugin_name() + "' declares no certificate"}};
  return j.dump(indent);
}

}  // namespace finhil::controller
