#pragma once
// Sampled-data invariant ellipsoids of loops with more than the two tracking-error states (docs/certificate.md,
// "Augmented loops"): the observer loop (tracking error + estimation error), the output loop (tracking error +
// derivative-filter state) and any loop with the armature inductance as a third plant state.
//
// The loop, one control period, exact ZOH:
//   z⁺ = A z + N n + G_v v + d,    v = −(K + g S) x_m,    x_m = C_m z + D_m n,
// n = the measurement errors (|n_i| ≤ noise_i, independent in every step), d = Σ_c E_c ∫₀ᵀ e^{A_p u} B_c
// w_c(T − u) du with |w_c(t)| ≤ r0_c + r1_c ρ_k (any measurable signal within the step; `held` channels are
// constant over the step), and g the robust gain of the law as implemented, with ρ_k free in [0, rho_max]:
//   boundary layer (full state / observer, eq. 27): ρ sat(ρ s/ε) = g s, g ∈ [min(ρ²/ε, ρ/s_max), ρ²/ε];
//   pointwise γ (output, eq. 33): g = ρ²/(2(C2 + c1q1 e1²)) ∈ [ρ²/(2(C2 + c1q1 e1_max²)), ρ²/(2 C2)];
//   constant γ (fixed output rules): g = g_const.
// The set E = {zᵀMz ≤ c} is PROVED invariant by a norm (LDI) bound: the map is affine in g, so the worst case
// over g is at the interval's end points (convexity); per ρ cell the interval hull is used (no closure needed
// in ρ); the noise and the disturbances' held parts form a zonotope whose vertices are enumerated; the worst
// state for each vertex is the exact maximum of a convex quadratic on the ball (trust-region dual: every dual
// point is an upper bound); the disturbances' within-step variation is a ball whose radius is an integral
// bounded by quadrature with an explicit closure. Pure math: no I/O.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace finhil::controller {

struct AugmentedLoop {
  std::vector<std::string> state_names;  ///< one name per component of z (the first two: θ̃_m, ω̃_m)
  Eigen::MatrixXd A;                     ///< n×n: z⁺ = A z + … without the law
  Eigen::MatrixXd N;                     ///< n×m: how the measurement errors enter without the law
  Eigen::VectorXd G_v;                   ///< n: how the law's v enters (ZOH of the plant input)
  Eigen::MatrixXd C_m, D_m;              ///< q×n, q×m: the law's input x_m
  Eigen::RowVectorXd K, S;               ///< 1×q: v = −(K + g S) x_m
  Eigen::VectorXd noise;                 ///< m: |n_i| ≤ noise_i
  enum class Gain { kBoundaryLayer, kPointwise, kConstant };
  Gain gain = Gain::kBoundaryLayer;
  double epsilon = 1.0;                  ///< boundary layer ε [V²]
  double C2 = 1.0, c1q1 = 0.0;           ///< pointwise γ: g = ρ²/(2(C2 + c1q1 e1²))
  Eigen::RowVectorXd e_row, e_noise;     ///< pointwise γ: e1 = e_row z + e_noise n (the measured angle error)
  double g_const = 0.0;                  ///< constant γ: g
  double rho_max = 0.0;                  ///< ρ_k ∈ [0, rho_max]
  double T = 1e-3;                       ///< control period [s]
  Eigen::MatrixXd A_p;                   ///< p×p continuous plant matrix the disturbances pass through
  struct Channel {
    std::string name;
    Eigen::VectorXd B;                   ///< p: input vector of the channel in the plant
    Eigen::MatrixXd E;                   ///< n×p: embedding of the plant's response into z
    double r0 = 0.0, r1 = 0.0;           ///< |w| ≤ r0 + r1 ρ_k
    bool held = false;                   ///< constant over the step (no within-step variation)
    int pieces = 1;                      ///< the step is split in this many equal pieces, each a generator
                                         ///< (its mean of w); the remaining within-step variation is a ball
  };
  std::vector<Channel> channels;
  int angle = 0, velocity = 1;           ///< indices of θ̃_m and ω̃_m in z
};

/// One invariance check of E = {zᵀMz ≤ c}: ratio = proved upper bound of max √(z⁺ᵀMz⁺/c) over E and every
/// admissible ρ, g, n, w (residual = the part of it from the disturbances' within-step variation and its
/// quadrature closure). proved = ratio ≤ 1. The witness: the state on ∂E, ρ, g and signs of the worst vertex.
struct AugmentedCheck {
  double ratio = 0.0, residual = 0.0;
  bool proved = false;
  Eigen::VectorXd z;
  double rho = 0.0, g = 0.0;
  std::vector<int> signs;  ///< per generator: noise components first, then each channel's pieces
};

struct AugmentedCertificate {
  bool exists = false;
  std::string reason;                    ///< why there is none, or how it was proved
  std::string method = "zoh_sampled_invariant_ellipsoid_ldi";
  std::vector<std::string> state_names;
  Eigen::MatrixXd M;
  double c = 0.0;
  double c_grid = 0.0;                   ///< the level the coarse search found (before the fine proof)
  Eigen::Matrix2d M2 = Eigen::Matrix2d::Identity();  ///< projection on (θ̃_m, ω̃_m): {x̃ᵀ M2 x̃ ≤ c}
  double bound_motor_rad = 0.0, bound_velocity_radps = 0.0;
  std::vector<double> extent;            ///< √(c (M⁻¹)_ii) per state
  double spectral_radius = 0.0;          ///< max over g ∈ [0, g_max] of the loop's spectral radius
  double v_peak = 0.0;                   ///< max |v| over E, every ρ, g and n [V]
  AugmentedCheck check;
  int rho_cells = 0, quadrature = 0, shapes_tried = 0;
  /// When no common quadratic Lyapunov function was found: 1 + g_max min_w Re H(e^{jw}) (the discrete circle
  /// criterion of the gain family; ≤ 0 proves there is none) and the largest gain swing it would allow.
  double circle_margin = 0.0, circle_gain_limit = 0.0;
};

/// Exact one-step map of the loop as implemented (the law's nonlinearity, not its LDI), for tests and
/// simulations: n the measurement errors, ρ_k, and per channel a bang-bang w = s (r0 + r1 ρ) on the first
/// T − τ of the step and −s (r0 + r1 ρ) on the last τ (held channels: w = s (r0 + r1 ρ)).
[[nodiscard]] Eigen::VectorXd augmented_step(const AugmentedLoop& L, const Eigen::VectorXd& z, const Eigen::VectorXd& n,
                                             double rho, const std::vector<double>& tau, const std::vector<int>& s);
/// The law's v = −(K + g S) x_m with g as implemented (sat / pointwise γ / constant).
[[nodiscard]] double augmented_law(const AugmentedLoop& L, const Eigen::VectorXd& z, const Eigen::VectorXd& n,
                                   double rho);

/// max over g ∈ [0, g_max] (or the constant g) of the loop's spectral radius, and the g where it is attained.
[[nodiscard]] double augmented_spectral_radius(const AugmentedLoop& L, double* g_at = nullptr);

/// Check E = {zᵀMz ≤ c} (see AugmentedCheck) on `rho_cells` cells of [0, ρ_max] and `quadrature` intervals of
/// the residual integral, with the channels split as the proof splits them (the load: ≥ 4 pieces per step).
[[nodiscard]] AugmentedCheck check_augmented(const AugmentedLoop& L, const Eigen::MatrixXd& M, double c,
                                             int rho_cells, int quadrature);

/// The smallest proved invariant ellipsoid (shape searched to minimise the θ̃_m projection). exists = false with
/// the reason when the loop is unstable at some g, no ellipsoid is invariant, or the set's angle projection
/// exceeds angle_limit_motor_rad. `warm`: a shape (e.g. the previous round of a fixed point) the search starts
/// from when it is better than its own candidate.
[[nodiscard]] AugmentedCertificate certify_augmented(const AugmentedLoop& L, double angle_limit_motor_rad,
                                                     const Eigen::MatrixXd* warm = nullptr);

}  // namespace finhil::controller
