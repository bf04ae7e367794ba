#pragma once
// design.json's `certificate` object (docs/records.md §design.json): its writer (certificate_to_json, what
// design_to_json embeds) and its reader (certificate_from_json, what the reporter scores a run against) in one
// place, so there is one schema. The record is plain data; NaN means "not given".
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/controller/certificate_kind.hpp"

namespace finhil::controller {

struct Design;

/// A malformed design.json certificate; the message names the file and the key ("FILE: key 'certificate.c': …").
class CertificateFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// certificate.assumptions: what the proof assumes about the run.
struct CertificateAssumptions {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool given = false;                  ///< the block is present
  double T_s = kNaN;                   ///< sample period the proof is for [s]
  double rho_max = kNaN, delta = kNaN, delta_feedforward = kNaN, delta_rho = kNaN;  ///< [V]
  double quant_theta_m_rad = kNaN;     ///< half-LSB of the potentiometer, motor side
  double quant_omega_m_radps = kNaN;   ///< half-LSB of the tachometer
  double noise_theta_m_rad = kNaN;     ///< declared noise bound beyond quantisation (0 = none)
  double noise_omega_m_radps = kNaN;
  double u_c_max_V = kNaN;
  std::optional<bool> saturation_free, no_can_loss, no_stale_samples;  ///< absent: assumed (docs/records.md)
  std::map<std::string, double> box;   ///< d1_min … U_max
};

/// certificate.inductance: the bound of the model with the armature inductance as a third state (informative).
struct CertificateInductance {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool given = false;
  std::optional<bool> exists;
  double bound_fin_deg = kNaN, bound_motor_deg = kNaN;
  std::string note;
};

/// The certified set E = { x~ᵀ M x~ ≤ c }, x~ = [θ_m − θ_mᵈ, ω_m − ω_mᵈ] (motor side), as design.json states it.
struct CertificateRecord {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  CertificateKind kind = CertificateKind::kNone;
  std::string method;                  ///< e.g. "zoh_sampled_invariant_ellipsoid"
  std::string origin;                  ///< "derived" | "declared" | "" (not stated)
  std::vector<std::string> state;      ///< coordinates of M
  double M[2][2] = {{kNaN, kNaN}, {kNaN, kNaN}};
  double c = kNaN;
  double bound_motor_deg = kNaN;       ///< projection of E on the motor-angle error
  double bound_fin_deg = kNaN;         ///< … on the fin-angle error
  std::string bound_source;            ///< "design.json" | "computed sqrt(c (M^-1)_11)"
  double intersample_peak_fin_deg = kNaN;
  double entry_time_s = kNaN;          ///< optional: the certificate's own claim "inside E after this time"
  nlohmann::json full;                 ///< optional augmented-state certificate (informative), null when absent
  CertificateInductance inductance;
  CertificateAssumptions assumptions;
  std::string note;
  [[nodiscard]] bool declared() const { return origin == "declared"; }
};

/// design.json's `certificate` of a design (kind, note; for a sampled ellipsoid M, c, bounds, assumptions,
/// proof, the augmented set and the 3-state bound).
[[nodiscard]] nlohmann::json certificate_to_json(const Design& d);

/// Reads design.json's `certificate` value (null → kind none). `file` names the file in errors; `gear` (θ_L/θ_m,
/// NaN if unknown) fills bound_fin_deg when the file has none; disagreements that are not errors (a stated bound
/// that differs from √(c (M⁻¹)₁₁)) are appended to `notes`. Throws CertificateFormatError naming file and key.
[[nodiscard]] CertificateRecord certificate_from_json(const nlohmann::json& certificate, const std::string& file,
                                                     double gear, std::vector<std::string>& notes);

}  // namespace finhil::controller
