// Controllers the bench did not design, in process: the plugin pool and declared certificates.
#include "evaluate_plugin.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "finhil/falsify/evaluate.hpp"
#include "finhil/plant/plant_card.hpp"

namespace finhil::falsify {

namespace {
namespace fc = finhil::controller;
namespace fp = finhil::plant;
using nlohmann::json;
constexpr double kR2D = 180.0 / std::numbers::pi;

double num_or(const json& o, const char* key, double dflt) {
  if (!o.is_object() || !o.contains(key) || !o[key].is_number()) return dflt;
  return o[key].get<double>();
}
}  // namespace

// ---- leases -----------------------------------------------------------------------------------------------------

ControllerLease::ControllerLease(PluginPool* pool, std::string key, std::unique_ptr<fc::PluginController> p)
    : pool_(pool), key_(std::move(key)), plugin_(std::move(p)), ctl_(plugin_.get()) {}

ControllerLease::~ControllerLease() {
  if (pool_ != nullptr && plugin_) pool_->give_back(key_, std::move(plugin_));
}

// ---- the pool ---------------------------------------------------------------------------------------------------

std::unique_ptr<fc::PluginController> PluginPool::create(const Recipe& r) {
  // As finhil-controller does (controller/node/controller_node.cpp): the design model is the card's nominal values
  // (the overrides are the plant's secret).
  const fp::PlantParams card = fp::parse_plant_card(r.card_yaml, r.card_path);
  return fc::load_plugin(r.params, card, r.card_yaml, r.period, r.ref);
}

fc::Design PluginPool::design(const bench::RunSpec& run, const std::string& key, const fc::ParamMap& params,
                              const fc::Reference& ref) {
  Recipe r{run.plan.plant_card_yaml, run.plant_card_path.empty() ? "plan" : run.plant_card_path,
           run.plan.control_period_s, params, ref};
  r.params.erase("reference_source");  // the node's, not the plugin's (controller_node.cpp)
  std::lock_guard<std::mutex> lk(mu_);
  std::unique_ptr<fc::PluginController> p = create(r);
  fc::Design d = p->design();
  d.certificate_note = "controller plugin '" + p->plugin_name() + "': no certificate declared";
  (void)apply_declared_certificate(json::parse(fc::plugin_design_json(*p)).value("certificate", json()), d);
  recipes_.insert_or_assign(key, std::move(r));
  free_[key].push_back(std::move(p));
  return d;
}

ControllerLease PluginPool::acquire(const std::string& key) {
  std::lock_guard<std::mutex> lk(mu_);
  auto& v = free_[key];
  if (!v.empty()) {
    std::unique_ptr<fc::PluginController> p = std::move(v.back());
    v.pop_back();
    return ControllerLease(this, key, std::move(p));
  }
  // Serialised create() (setup, not the cycle): the library is opened again (dlopen counts references).
  return ControllerLease(this, key, create(recipes_.at(key)));
}

void PluginPool::give_back(const std::string& key, std::unique_ptr<fc::PluginController> p) {
  std::lock_guard<std::mutex> lk(mu_);
  free_[key].push_back(std::move(p));
}

// ---- declared certificates --------------------------------------------------------------------------------------

bool apply_declared_certificate(const json& cert, fc::Design& d) {
  if (!cert.is_object() || cert.value("kind", std::string()) != "sampled_ellipsoid") return false;
  const json& M = cert.at("M");
  Eigen::Matrix2d m;
  m << M.at(0).at(0).get<double>(), M.at(0).at(1).get<double>(), M.at(1).at(0).get<double>(), M.at(1).at(1).get<double>();
  const double c = cert.at("c").get<double>();
  const double det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
  if (!(std::isfinite(c) && c > 0.0 && m(0, 0) > 0.0 && det > 0.0))
    throw std::runtime_error("declared certificate: M must be positive definite and c > 0 (got c = " + std::to_string(c) + ")");
  d.certificate = fc::CertificateKind::kSampledEllipsoid;
  d.sampled.ellipse.M = m;
  d.sampled.ellipse.c = c;
  // The reporter's bound: design.json's bound_motor_deg when given, else √(c (M⁻¹)₁₁).
  const double bm_deg = num_or(cert, "bound_motor_deg", kNaN);
  d.sampled.ellipse.bound_motor_rad = std::isfinite(bm_deg) ? bm_deg / kR2D : std::sqrt(c * m(1, 1) / det);
  const json a = cert.value("assumptions", json::object());
  const json q = a.value("quantisation", json::object()), nb = a.value("noise_bound", json::object());
  // Not stated: the reporter cannot check the noise assumption (unavailable, never violated) — nor do we.
  const double inf = std::numeric_limits<double>::infinity();
  d.sampled.quantisation = {num_or(q, "theta_m_rad", inf), num_or(q, "omega_m_radps", inf)};
  d.sampled.noise_bound = {num_or(nb, "theta_m_rad", 0.0), num_or(nb, "omega_m_radps", 0.0)};
  d.sampled.saturation_free = a.value("saturation_free", json(true)).is_boolean() ? a.value("saturation_free", true) : true;
  d.certificate_note = "declared, not derived: " + cert.value("note", std::string("declared by the controller's owner"));
  return true;
}

fc::Design external_design(const bench::RunSpec& run) {
  const fp::PlantParams pp =
      fp::parse_plant_card(run.plan.plant_card_yaml, run.plant_card_path.empty() ? "plan" : run.plant_card_path);
  fc::Design d;
  d.controller = "external";
  d.control_period = run.plan.control_period_s;
  d.gear = pp.gear();
  d.u_c_max = pp.u_c_max;
  d.uses_tachometer = run.controller_profile.uses_tachometer;
  d.certificate = fc::CertificateKind::kNone;
  d.certificate_note = "external controller: no certificate declared in its profile";
  if (!run.controller_profile.certificate_json.empty())
    (void)apply_declared_certificate(json::parse(run.controller_profile.certificate_json), d);
  return d;
}

}  // namespace finhil::falsify
