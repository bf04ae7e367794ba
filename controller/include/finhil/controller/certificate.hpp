#pragma once
// Sampled-data practical-stability certificate of the robust full-state loop (docs/certificate.md).
//
// The loop that runs: the design model ẋ̃ = A x̃ + B (v + w(t)) (eq. 16–24 with the feed-forward lumping) is
// sampled at T with a zero-order hold, v_k = −K x̃ᵐ_k − ρ_k sat(ρ_k S x̃ᵐ_k / ε) (eq. 26–28 as implemented,
// S = BᵀP), x̃ᵐ_k = x̃_k + n_k with |n_k,i| ≤ noise_i (quantisation + declared noise), ρ_k any value in
// [0, rho_max] in every step, and |w(t)| ≤ ρ_k + δ within the step. The certificate is an ellipse
// E = {x̃ᵀ M x̃ ≤ c} that this uncertain map sends into itself, proved on grids whose gaps are closed by explicit
// Lipschitz bounds. Pure math: no I/O.
#include <Eigen/Dense>
#include <cstdint>
#include <string>

namespace finhil::controller {

/// The armature inductance inside the 2-D construction (docs/certificate.md, "The 3-state bound on the exact
/// construction"). With j̃ the current error (j = K_t i/I_eq) the exact 3-state ZOH projected on x̃ is
///   x̃⁺ = Φ x̃ + Γ v + (Φ3)_{x̃,j} j̃_k + d,
/// and j̃_k at the sample lies in an invariant interval |j̃_k| ≤ J̄: its effect is one held generator ±memory.
/// The disturbance keeps the 2-state kernel e^{Au}B (one switch); what the 3-state kernels add is bounded
/// componentwise by `residual` (|Δx̃_i| ≤ residual_i), added through the triangle inequality.
struct SampledLag {
  bool on = false;
  Eigen::Matrix2d Phi = Eigen::Matrix2d::Identity();  ///< (e^{A3 T})_{x̃,x̃}
  Eigen::Vector2d Gamma = Eigen::Vector2d::Zero();    ///< (Γ3)_{x̃}: the command through the current
  Eigen::Vector2d memory = Eigen::Vector2d::Zero();   ///< (e^{A3 T})_{x̃,j} J̄ (either sign in every step)
  Eigen::Vector2d residual = Eigen::Vector2d::Zero(); ///< componentwise bound of the kernels' difference [rad, rad/s]
};

/// The sampled loop a certificate is proved for (motor side: rad, rad/s, V).
struct SampledLoop {
  double a1 = 0.0, b1 = 0.0;          ///< A = [[0, 1], [0, a1]], B = [0, b1]ᵀ
  double T = 1e-3;                    ///< control period [s]
  Eigen::RowVector2d K = Eigen::RowVector2d::Zero();
  Eigen::RowVector2d S = Eigen::RowVector2d::Zero();  ///< s = S x̃ (= BᵀP x̃; μ = s ρ)
  double epsilon = 1.0;               ///< boundary layer of eq. 27 [V²]
  double rho_max = 0.0;               ///< largest ρ_k the law may evaluate [V]
  double delta = 0.0;                 ///< |w(t)| ≤ ρ_k + δ [V]
  Eigen::Vector2d noise = Eigen::Vector2d::Zero();  ///< |x̃ᵐ − x̃| ≤ noise, componentwise [rad, rad/s]
  SampledLag lag;                     ///< off: the 2-state plant of eq. 16
};

/// Grid resolution of one invariance check (the gaps are closed by Lipschitz terms, so any size is a proof;
/// finer grids only make the closure margin smaller).
struct CertificateGrid {
  int boundary = 256;   ///< points on ∂E
  int rho = 16;         ///< ρ values in [0, rho_max]
  int tau = 16;         ///< switch times of the bang-bang disturbance in [0, T]
};

/// One invariance check of E = {xᵀMx ≤ c}. ratio = max over the grid of √(x⁺ᵀMx⁺/c); closure = the Lipschitz
/// term that covers the gaps between grid points; proved = ratio + closure ≤ 1.
struct InvarianceCheck {
  double ratio = 0.0, closure = 0.0;
  Eigen::Vector3d closure_terms = Eigen::Vector3d::Zero();  ///< the closure's parts: x, switch time τ, ρ
  bool proved = false;
  bool complete = true;  ///< false: stopped at the first point that decides a failure (ratio is then a lower bound)
  // The worst grid point (a witness that leaves a set that is too small).
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  double rho = 0.0, tau = 0.0;
  int sign_noise = 1, sign_w = 1;
};

struct EllipseCertificate {
  bool exists = false;
  std::string reason;                           ///< why there is none, or how it was proved
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity();
  double c = 0.0;
  double c_grid = 0.0;                          ///< the level where the grid check alone (no closure) holds
  double bound_motor_rad = 0.0;                 ///< √(c (M⁻¹)₁₁)
  double bound_velocity_radps = 0.0;            ///< √(c (M⁻¹)₂₂)
  double intersample_motor_rad = 0.0;           ///< max |x̃₁(t)| between samples starting in E
  double spectral_radius = 0.0;                 ///< max over ρ of the linear-region loop's spectral radius
  InvarianceCheck check;                        ///< the proving check
  CertificateGrid grid;
  int shapes_tried = 0;
  std::uint64_t key = 0;   ///< certificate_key of the inputs it was proved for
  bool cache_hit = false;  ///< this result came from the design-time memo (same key proved earlier)
};

/// Version of the construction; part of every key, so a changed construction never reuses an old result.
inline constexpr int kCertificateVersion = 2;

/// Hash of every input of certify_full_state (exact bits) and kCertificateVersion.
[[nodiscard]] std::uint64_t certificate_key(const SampledLoop& L, double angle_limit_motor_rad) noexcept;

/// Exact ZOH of A = [[0,1],[0,a1]], B = [0,b1]ᵀ over τ: Φ(τ) and G(τ) = ∫₀^τ e^{As} B ds.
[[nodiscard]] Eigen::Matrix2d zoh_phi(double a1, double tau) noexcept;
[[nodiscard]] Eigen::Vector2d zoh_gamma(double a1, double b1, double tau) noexcept;

/// The implemented law's deviation from u_ff for a measured error (what RobustFullStateController applies):
/// v = −K x̃ᵐ − ρ sat(ρ S x̃ᵐ / ε).
[[nodiscard]] double sampled_law(const SampledLoop& L, const Eigen::Vector2d& x_meas, double rho) noexcept;

/// Largest |K n| + |ρ sat(ρ S(x + n)/ε) − ρ sat(ρ S x/ε)| over the measurement errors [V].
[[nodiscard]] double sampled_noise_effect(const SampledLoop& L, double rho) noexcept;

/// One step of the 2-state sampled loop (the lag is ignored) with a bang-bang disturbance: w = s_w (ρ + δ) on [0, T − τ), −s_w (ρ + δ)
/// on [T − τ, T) (one switch), measurement error n. Exact (closed-form ZOH).
[[nodiscard]] Eigen::Vector2d sampled_step(const SampledLoop& L, const Eigen::Vector2d& x, const Eigen::Vector2d& n,
                                           double rho, double tau, int s_w) noexcept;

/// Check E = {xᵀMx ≤ c} (see InvarianceCheck).
[[nodiscard]] InvarianceCheck check_invariance(const SampledLoop& L, const Eigen::Matrix2d& M, double c,
                                               const CertificateGrid& grid);

namespace detail {
/// check_invariance that may stop early once the answer is known to be "fails": kGridFails stops when the grid
/// ratio exceeds 1, kProofFails when ratio + closure exceeds 1 (the result is then incomplete, never proved).
enum class StopAt : std::uint8_t { kNever, kGridFails, kProofFails };
[[nodiscard]] InvarianceCheck check_invariance_until(const SampledLoop& L, const Eigen::Matrix2d& M, double c,
                                                     const CertificateGrid& grid, StopAt stop);
/// Largest |h x̃ + γ v(x̃ + n, ρ)| over E = {x̃ᵀMx̃ ≤ c}, ρ ∈ [0, ρ_max] and the noise (|ρ sat| ≤ ρ): an
/// explicit upper bound √(c (h − γK) M⁻¹ (h − γK)ᵀ) + |γ| (ρ_max + ν(ρ_max)).
[[nodiscard]] double max_affine_of_law(const SampledLoop& L, const Eigen::Matrix2d& M, double c, const Eigen::RowVector2d& h,
                                       double gamma) noexcept;
/// certify_full_state without the memo (benchmarks).
[[nodiscard]] EllipseCertificate certify_full_state_uncached(const SampledLoop& L, double angle_limit_motor_rad);
}  // namespace detail

/// The smallest proved invariant ellipse, shape M optimised for the angle projection. exists = false (with the
/// reason) when the sampled loop is unstable at some ρ or no ellipse up to `c_limit_motor_rad` is invariant.
/// Memoised by certificate_key within the process (thread-safe; design time only).
[[nodiscard]] EllipseCertificate certify_full_state(const SampledLoop& L, double angle_limit_motor_rad);

}  // namespace finhil::controller
