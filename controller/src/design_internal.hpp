#pragma once
// Private to finhil_controller: the parameter reader and the design steps shared by the four controller
// designs (design_pid.cpp, design_full_state.cpp, design_output.cpp, design_observer.cpp). Not installed.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <complex>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller::detail {

inline constexpr double kRad2Deg = 180.0 / std::numbers::pi;

/// A matrix as design.json writes it: an array of rows.
nlohmann::json matrix_json(const Eigen::MatrixXd& M);

/// A number as printed in resolved parameters and messages (10 significant digits).
std::string num(double v);

/// Reads parameters, records resolved values, rejects unknown keys at the end.
class Params {
 public:
  Params(const std::string& ctl, const ParamMap& m, ParamMap& resolved) : ctl_(ctl), m_(m), out_(resolved) {}

  [[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why) const;
  bool has(const std::string& k);
  double number(const std::string& k, double def);
  double required_after_default(const std::string& k);  // only call when has(k)
  void record(const std::string& k, double v);
  void record(const std::string& k, const std::string& v);
  std::string choice(const std::string& k, const std::string& def, const std::vector<std::string>& allowed);
  const std::string& raw(const std::string& k) const { return m_.at(k); }
  void check_unknown() const;
  const std::set<std::string>& known() const { return known_; }

 private:
  double parse(const std::string& k, const std::string& s) const;
  std::string ctl_;
  const ParamMap& m_;
  ParamMap& out_;
  std::set<std::string> known_;
};

/// "-150" | "-100+80j" | "-100-80j"
std::complex<double> parse_complex(Params& P, const std::string& key, const std::string& tok);
/// poles=a[,b]  (one real → double pole; one complex → with its conjugate)
Poles2 parse_poles(Params& P, const std::string& key);
void require_lhp(Params& P, const std::string& key, const std::string& val, const Poles2& p, const char* what);
std::string poles_str(const Poles2& p);
/// Target poles of the linear part, shared by every controller (fair comparison): poles=… or
/// bandwidth ω_n [rad/s] and damping ζ (default 150 rad/s, ζ = 1: a double pole at −150).
Poles2 target_poles(Params& P);
Lumping parse_lumping(Params& P);
/// lumping, rho_margin, rho_extra → d.rho_fn.
void make_bounding(Params& P, Design& d, const plant::PlantParams& plant);
/// ρ range and |u_ff| range along the reference (x̃ = 0).
void reference_ranges(Design& d, const ReferenceGenerator& ref);
/// Q of eq. (29), default diag(ω_n², 1).
Eigen::Matrix2d parse_Q(Params& P, double wn2);
/// Numerical SPR check of H(s) = C (sI − Ā)⁻¹ B (Ā Hurwitz, Re H(jω) > 0 ∀ω, lim ω² Re H(jω) > 0).
void spr_check(Design& d, const Eigen::Matrix2d& Abar, const Eigen::RowVector2d& C);

/// Feed-forward ZOH error within a step (δ_ff of the sampled-data certificates): max over the reference of
/// |u_ff(t_k + τ) − u_ff(t_k)|, τ ∈ [0, T], with its sub-step closure, plus half the command's wire quantum.
double feedforward_zoh_error(const Design& d, const ReferenceGenerator& ref);
/// Largest |θ^d|, |ω^d|, |α^d| (motor side) along the design horizon, sampled at T/4.
struct ReferenceExtremes {
  double theta = 0.0, omega = 0.0, alpha = 0.0;
};
ReferenceExtremes reference_extremes(const Design& d, const ReferenceGenerator& ref);
/// Eqs. (16)–(29): K, Q, P of the Lyapunov equation, ρ, ε (the FullStatePart) and C = BᵀP; shared by
/// robust_full_state and robust_observer.
void state_feedback_part(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref);

/// certify_full_state through the cross-process store (certificate_cache.cpp): a stored proof is used only when
/// its key and schema match and its invariance check proves again on the stored set; `hit` says which. A null
/// store is certify_full_state.
EllipseCertificate certify_full_state_stored(const SampledLoop& L, double angle_limit_motor_rad,
                                             CertificateStore* store, bool& hit);

/// certify_augmented through the store (the same re-check on a hit: check_augmented on the stored set).
AugmentedCertificate certify_augmented_stored(const AugmentedLoop& L, double angle_limit_motor_rad,
                                              const Eigen::MatrixXd* warm, CertificateStore* store, bool& hit);

// One design per controller; each reads its parameters through P and fills d (plant coefficients already set).
void design_pid(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref);
/// `store` (may be null): the cross-process cache of the sampled-data proofs (certificate_store.hpp).
void design_full_state(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                       CertificateStore* store);
void design_output(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                   CertificateStore* store);
void design_observer(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                     CertificateStore* store);

}  // namespace finhil::controller::detail
