#pragma once
// The bounding function ρ of Assumption 2 (eq. 25 / 63), computed from the plant card's uncertainty box —
// never from the emulator's truth.
//
// T_L = C_Q(θ_L, θ̇_L; d) · q · U², q = ½ ρ_f A_R. For both load laws C_Q is a sum of terms each of which
// contains exactly one uncertain coefficient (d1 θ, d2 θ³ | d1 θ, d2 θ², d3 θ̇, d4 θ̇², d5), so interval
// arithmetic over the box is EXACT (no dependency problem): C_Q ∈ [c_lo, c_hi] with each term's interval at
// the end points of its d_i (monotone in d_i). U² ∈ [U_min², U_max²] multiplies independently, so
// T_L ∈ [min(c_lo U_min², c_lo U_max²), max(c_hi U_min², c_hi U_max²)]·q, again exact.
// e = (k + c1 T_L)/b1 (eq. 24) is affine in T_L, so max_box |e| = max(|k + c1 T_lo|, |k + c1 T_hi|)/b1 where
// k = a1 x2^d − ẋ2^d (paper lumping) or k = 0 (feed-forward lumping: the controller adds
// u_ff = (ẋ2^d − a1 x2^d)/b1 and only the load is uncertain).
// ρ = margin · max_box |e| + extra (margin ≥ 1 and extra ≥ 0 cover unmodelled effects: inductance, friction).
#include "finhil/controller/types.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller {

enum class Lumping : std::uint8_t {
  kPaper,        ///< e = (a1 x2^d + c1 T_L − ẋ2^d)/b1, eq. (24): known reference terms inside ρ
  kFeedforward,  ///< u += (ẋ2^d − a1 x2^d)/b1; e = c1 T_L / b1: ρ bounds only the load
};
[[nodiscard]] const char* to_string(Lumping l) noexcept;

struct Interval {
  double lo = 0.0, hi = 0.0;
};

class BoundingFunction {
 public:
  BoundingFunction() = default;
  BoundingFunction(const plant::PlantParams& plant, Lumping lumping, double margin, double extra);

  /// Exact range of T_L [N·m] over the box at fin angle θ_L [rad] and rate θ̇_L [rad/s]. Real-time.
  [[nodiscard]] Interval load_torque_range(double theta_L, double theta_L_dot) const noexcept;
  /// ρ at motor state (x1, x2) and reference r [V]. Real-time.
  [[nodiscard]] double operator()(double x1, double x2, const RefSample& r) const noexcept;
  /// max_box |e| without margin/extra (for tests and the design report). Real-time.
  [[nodiscard]] double max_abs_e(double x1, double x2, const RefSample& r) const noexcept;
  /// The known part k of e: a1 x2^d − ẋ2^d for paper lumping, 0 for feed-forward.
  [[nodiscard]] double known_term(const RefSample& r) const noexcept;
  /// Feed-forward command (ẋ2^d − a1 x2^d)/b1 for feed-forward lumping, 0 for the paper's.
  [[nodiscard]] double feedforward(const RefSample& r) const noexcept;

  /// Lipschitz constant of e in the Euclidean norm of (x̃1, x̃2), valid for |θ_L| ≤ theta_L_lim and
  /// |θ̇_L| ≤ theta_L_dot_lim (used for the cone bound m2 of eq. 43). Includes `margin`.
  [[nodiscard]] double lipschitz(double theta_L_lim, double theta_L_dot_lim) const noexcept;
  /// The same split by direction: |e(x̃) − e(0)| ≤ a |x̃1| + b |x̃2| (a [V/rad], b [V/(rad/s)], motor side).
  struct Lipschitz2 {
    double a = 0.0, b = 0.0;
  };
  [[nodiscard]] Lipschitz2 lipschitz_components(double theta_L_lim, double theta_L_dot_lim) const noexcept;

  [[nodiscard]] Lumping lumping() const noexcept { return lumping_; }
  [[nodiscard]] double margin() const noexcept { return margin_; }
  [[nodiscard]] double extra() const noexcept { return extra_; }

 private:
  plant::LoadModel model_ = plant::LoadModel::kEq14;
  plant::UncertaintyBox box_{};
  double q_ = 0.0, a1_ = 0.0, b1_ = 1.0, c1_ = 0.0, gear_ = 1.0;
  Lumping lumping_ = Lumping::kFeedforward;
  double margin_ = 1.0, extra_ = 0.0;
};

}  // namespace finhil::controller
