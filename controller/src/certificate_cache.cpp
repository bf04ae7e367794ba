// The sampled-data proofs through a CertificateStore (certificate_store.hpp): the full-state ellipse, keyed by
// certificate_key (every input bit and the construction's version), and the augmented ellipsoid of the observer
// and output loops, keyed by a hash of every field of the loop, the angle limit and the warm start. A stored
// proof is used only when its schema and key match and its invariance check, rerun on the stored set, proves
// again with the same numbers; anything else is computed afresh and stored.
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "design_internal.hpp"
#include "finhil/controller/certificate_augmented.hpp"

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

// FNV-1a over exact bits (doubles), sizes, strings and ints.
struct Hasher {
  std::uint64_t h = 14695981039346656037ull;
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
  void num(double v) { bytes(&v, sizeof v); }
  void integer(long long v) { bytes(&v, sizeof v); }
  void str(const std::string& s) {
    integer(static_cast<long long>(s.size()));
    bytes(s.data(), s.size());
  }
  void mat(const Eigen::MatrixXd& m) {
    integer(m.rows());
    integer(m.cols());
    for (Eigen::Index i = 0; i < m.size(); ++i) num(m.data()[i]);
  }
};

std::string augmented_key(const AugmentedLoop& L, double angle_limit, const Eigen::MatrixXd* warm) {
  Hasher k;
  k.str("augmented/1");
  for (const auto& s : L.state_names) k.str(s);
  for (const Eigen::MatrixXd& m : {L.A, L.N, Eigen::MatrixXd(L.G_v), L.C_m, L.D_m, Eigen::MatrixXd(L.K),
                                   Eigen::MatrixXd(L.S), Eigen::MatrixXd(L.noise), Eigen::MatrixXd(L.e_row),
                                   Eigen::MatrixXd(L.e_noise), L.A_p})
    k.mat(m);
  k.integer(static_cast<int>(L.gain));
  for (double v : {L.epsilon, L.C2, L.c1q1, L.g_const, L.rho_max, L.T, angle_limit}) k.num(v);
  k.integer(L.angle);
  k.integer(L.velocity);
  for (const auto& c : L.channels) {
    k.str(c.name);
    k.mat(Eigen::MatrixXd(c.B));
    k.mat(c.E);
    k.num(c.r0);
    k.num(c.r1);
    k.integer(c.held);
    k.integer(c.pieces);
  }
  k.integer(warm != nullptr);
  if (warm) k.mat(*warm);
  std::ostringstream os;
  os << "augmented-" << std::hex << std::setw(16) << std::setfill('0') << k.h;
  return os.str();
}

json matn(const Eigen::MatrixXd& m) { return matrix_json(m); }
Eigen::MatrixXd matn_from(const json& a) {
  const auto rows = static_cast<Eigen::Index>(a.size());
  const auto cols = rows ? static_cast<Eigen::Index>(a.at(0).size()) : 0;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const json& r = a.at(static_cast<std::size_t>(i));
    if (static_cast<Eigen::Index>(r.size()) != cols) throw std::runtime_error("ragged matrix");
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = r.at(static_cast<std::size_t>(j)).get<double>();
  }
  return m;
}

json to_json(const AugmentedCertificate& C, const std::string& key) {
  const AugmentedCheck& k = C.check;
  return {{"schema", kSchema}, {"key", key}, {"exists", C.exists}, {"reason", C.reason}, {"method", C.method},
          {"state_names", C.state_names}, {"M", matn(C.M)}, {"c", C.c}, {"c_grid", C.c_grid},
          {"M2", matn(C.M2)}, {"bound_motor_rad", C.bound_motor_rad},
          {"bound_velocity_radps", C.bound_velocity_radps}, {"extent", C.extent},
          {"spectral_radius", C.spectral_radius}, {"v_peak", C.v_peak}, {"rho_cells", C.rho_cells},
          {"quadrature", C.quadrature}, {"shapes_tried", C.shapes_tried}, {"circle_margin", C.circle_margin},
          {"circle_gain_limit", C.circle_gain_limit},
          {"check", {{"ratio", k.ratio}, {"residual", k.residual}, {"proved", k.proved},
                     {"z", std::vector<double>(k.z.data(), k.z.data() + k.z.size())}, {"rho", k.rho},
                     {"g", k.g}, {"signs", k.signs}}}};
}

std::optional<AugmentedCertificate> verified_augmented(const std::string& text, const std::string& key,
                                                       const AugmentedLoop& L) {
  try {
    const json j = json::parse(text);
    if (j.at("schema") != kSchema || j.at("key") != key || !j.at("exists").get<bool>()) return std::nullopt;
    AugmentedCertificate C;
    C.exists = true;
    C.reason = j.at("reason").get<std::string>();
    C.method = j.at("method").get<std::string>();
    C.state_names = j.at("state_names").get<std::vector<std::string>>();
    C.M = matn_from(j.at("M"));
    C.c = j.at("c").get<double>();
    C.c_grid = j.at("c_grid").get<double>();
    const Eigen::MatrixXd M2 = matn_from(j.at("M2"));
    if (M2.rows() != 2 || M2.cols() != 2) return std::nullopt;
    C.M2 = M2;
    C.bound_motor_rad = j.at("bound_motor_rad").get<double>();
    C.bound_velocity_radps = j.at("bound_velocity_radps").get<double>();
    C.extent = j.at("extent").get<std::vector<double>>();
    C.spectral_radius = j.at("spectral_radius").get<double>();
    C.v_peak = j.at("v_peak").get<double>();
    C.rho_cells = j.at("rho_cells").get<int>();
    C.quadrature = j.at("quadrature").get<int>();
    C.shapes_tried = j.at("shapes_tried").get<int>();
    C.circle_margin = j.at("circle_margin").get<double>();
    C.circle_gain_limit = j.at("circle_gain_limit").get<double>();
    const json& k = j.at("check");
    C.check.ratio = k.at("ratio").get<double>();
    C.check.residual = k.at("residual").get<double>();
    C.check.proved = k.at("proved").get<bool>();
    const auto z = k.at("z").get<std::vector<double>>();
    C.check.z = Eigen::Map<const Eigen::VectorXd>(z.data(), static_cast<Eigen::Index>(z.size()));
    C.check.rho = k.at("rho").get<double>();
    C.check.g = k.at("g").get<double>();
    C.check.signs = k.at("signs").get<std::vector<int>>();
    // Re-prove on the stored set: the same check must prove it with the same ratio and residual.
    const Eigen::Index n = L.A.rows();
    if (C.M.rows() != n || C.M.cols() != n || !(C.c > 0.0) || C.rho_cells <= 0 || C.quadrature <= 0 ||
        C.state_names != L.state_names || static_cast<Eigen::Index>(C.extent.size()) != n)
      return std::nullopt;
    const AugmentedCheck again = check_augmented(L, C.M, C.c, C.rho_cells, C.quadrature);
    if (!again.proved || again.ratio != C.check.ratio || again.residual != C.check.residual) return std::nullopt;
    const Eigen::MatrixXd Mi = C.M.inverse();
    const double bm = std::sqrt(C.c * Mi(L.angle, L.angle)), bv = std::sqrt(C.c * Mi(L.velocity, L.velocity));
    if (!(std::abs(bm - C.bound_motor_rad) <= 1e-9 * bm) || !(std::abs(bv - C.bound_velocity_radps) <= 1e-9 * bv))
      return std::nullopt;
    return C;
  } catch (const std::exception&) {
    return std::nullopt;  // corrupt text or a missing field: recomputed
  }
}

}  // namespace

AugmentedCertificate certify_augmented_stored(const AugmentedLoop& L, double angle_limit, const Eigen::MatrixXd* warm,
                                              CertificateStore* store, bool& hit) {
  hit = false;
  if (!store) return certify_augmented(L, angle_limit, warm);
  const std::string key = augmented_key(L, angle_limit, warm);
  if (const auto text = store->load(key))
    if (auto C = verified_augmented(*text, key, L)) {
      hit = true;
      return *C;
    }
  AugmentedCertificate C = certify_augmented(L, angle_limit, warm);
  if (C.exists) store->save(key, to_json(C, key).dump());
  return C;
}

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
