// The sampled-data proof of the full-state loop through a CertificateStore (certificate_store.hpp): the stored
// text is the EllipseCertificate as JSON, keyed by certificate_key (every input bit and the construction's
// version). A stored proof is used only when its schema and key match and its invariance check, rerun on the
// stored M and c with the stored grid, proves again with the same ratio and closure; anything else is computed
// afresh and stored.
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "design_internal.hpp"

namespace finhil::controller::detail {

namespace {

using nlohmann::json;
constexpr const char* kSchema = "finhil-ellipse-certificate/1";

std::string store_key(const SampledLoop& L, double angle_limit) {
  std::ostringstream os;
  os << "full_state-" << std::hex << std::setw(16) << std::setfill('0') << certificate_key(L, angle_limit);
  return os.str();
}

json to_json(const EllipseCertificate& E, const std::string& key) {
  const InvarianceCheck& k = E.check;
  return {{"schema", kSchema},
          {"key", key},
          {"exists", E.exists},
          {"reason", E.reason},
          {"M", {E.M(0, 0), E.M(0, 1), E.M(1, 0), E.M(1, 1)}},
          {"c", E.c},
          {"c_grid", E.c_grid},
          {"bound_motor_rad", E.bound_motor_rad},
          {"bound_velocity_radps", E.bound_velocity_radps},
          {"intersample_motor_rad", E.intersample_motor_rad},
          {"spectral_radius", E.spectral_radius},
          {"grid", {E.grid.boundary, E.grid.rho, E.grid.tau}},
          {"shapes_tried", E.shapes_tried},
          {"check",
           {{"ratio", k.ratio}, {"closure", k.closure},
            {"closure_terms", {k.closure_terms(0), k.closure_terms(1), k.closure_terms(2)}},
            {"proved", k.proved}, {"complete", k.complete}, {"x", {k.x(0), k.x(1)}}, {"rho", k.rho},
            {"tau", k.tau}, {"sign_noise", k.sign_noise}, {"sign_w", k.sign_w}}}};
}

// The stored proof, if it is one for exactly this loop and it proves again; nullopt otherwise.
std::optional<EllipseCertificate> verified(const std::string& text, const std::string& key, const SampledLoop& L,
                                           double angle_limit) {
  try {
    const json j = json::parse(text);
    if (j.at("schema") != kSchema || j.at("key") != key || !j.at("exists").get<bool>()) return std::nullopt;
    EllipseCertificate E;
    E.exists = true;
    E.reason = j.at("reason").get<std::string>();
    const auto& m = j.at("M");
    E.M << m.at(0).get<double>(), m.at(1).get<double>(), m.at(2).get<double>(), m.at(3).get<double>();
    E.c = j.at("c").get<double>();
    E.c_grid = j.at("c_grid").get<double>();
    E.bound_motor_rad = j.at("bound_motor_rad").get<double>();
    E.bound_velocity_radps = j.at("bound_velocity_radps").get<double>();
    E.intersample_motor_rad = j.at("intersample_motor_rad").get<double>();
    E.spectral_radius = j.at("spectral_radius").get<double>();
    E.grid = {j.at("grid").at(0).get<int>(), j.at("grid").at(1).get<int>(), j.at("grid").at(2).get<int>()};
    E.shapes_tried = j.at("shapes_tried").get<int>();
    const json& k = j.at("check");
    InvarianceCheck& C = E.check;
    C.ratio = k.at("ratio").get<double>();
    C.closure = k.at("closure").get<double>();
    for (int i = 0; i < 3; ++i) C.closure_terms(i) = k.at("closure_terms").at(static_cast<std::size_t>(i)).get<double>();
    C.proved = k.at("proved").get<bool>();
    C.complete = k.at("complete").get<bool>();
    C.x << k.at("x").at(0).get<double>(), k.at("x").at(1).get<double>();
    C.rho = k.at("rho").get<double>();
    C.tau = k.at("tau").get<double>();
    C.sign_noise = k.at("sign_noise").get<int>();
    C.sign_w = k.at("sign_w").get<int>();
    // Re-prove: the same check on the stored set must give the stored numbers (the check is deterministic).
    if (!(E.c > 0.0) || !(E.M.determinant() > 0.0) || !(E.M(0, 0) > 0.0) || E.grid.boundary <= 0 ||
        E.grid.rho <= 0 || E.grid.tau <= 0)
      return std::nullopt;
    const InvarianceCheck again = check_invariance(L, E.M, E.c, E.grid);
    if (!again.proved || again.ratio != C.ratio || again.closure != C.closure) return std::nullopt;
    const Eigen::Matrix2d Mi = E.M.inverse();
    const double bm = std::sqrt(E.c * Mi(0, 0)), bv = std::sqrt(E.c * Mi(1, 1));
    if (!(std::abs(bm - E.bound_motor_rad) <= 1e-9 * bm) || !(std::abs(bv - E.bound_velocity_radps) <= 1e-9 * bv) ||
        !(E.bound_motor_rad < angle_limit) || !(E.intersample_motor_rad >= E.bound_motor_rad))
      return std::nullopt;
    E.key = certificate_key(L, angle_limit);
    E.cache_hit = true;
    return E;
  } catch (const std::exception&) {
    return std::nullopt;  // corrupt text or a missing field: recomputed
  }
}

}  // namespace

EllipseCertificate certify_full_state_stored(const SampledLoop& L, double angle_limit, CertificateStore* store,
                                             bool& hit) {
  hit = false;
  if (!store) return certify_full_state(L, angle_limit);
  const std::string key = store_key(L, angle_limit);
  if (const auto text = store->load(key))
    if (auto E = verified(*text, key, L, angle_limit)) {
      hit = true;
      return *E;
    }
  EllipseCertificate E = certify_full_state(L, angle_limit);
  if (E.exists) store->save(key, to_json(E, key).dump());
  return E;
}

}  // namespace finhil::controller::detail
