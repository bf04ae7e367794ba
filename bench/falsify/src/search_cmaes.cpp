// cmaes: CMA-ES (Hansen's (mu/mu_w, lambda) with rank-one and rank-mu updates and cumulative step-size
// adaptation) on Eigen, with IPOP restarts (population doubled, new random mean) when the step size collapses,
// the covariance degenerates or the best value stagnates. Box [0, 1]^n: a sample outside is evaluated at its
// projection and told the value plus a quadratic penalty of the distance (the update uses the raw sample).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "finhil/falsify/search.hpp"

namespace finhil::falsify {
namespace {

class CmaesSearch final : public Search {
 public:
  CmaesSearch(std::size_t n, std::uint64_t seed) : n_(static_cast<int>(n)), rng_(seed ^ 0x434D4145ull) {
    lambda0_ = 4 + static_cast<int>(std::floor(3.0 * std::log(static_cast<double>(n_))));
    start(lambda0_, true);
  }

  std::vector<Point> ask(std::size_t max_n) override {
    // Always a whole generation (deterministic whatever -j or the remaining budget); the driver evaluates only
    // the first max_n of it and tells those — a partial generation then ends the search (budget spent).
    raw_.clear();
    std::vector<Point> out;
    const auto count = static_cast<std::size_t>(lambda_);
    for (std::size_t k = 0; k < count && k < std::max<std::size_t>(max_n, 1); ++k) {
      Eigen::VectorXd z(n_);
      for (int i = 0; i < n_; ++i) z(i) = rng_.normal();
      const Eigen::VectorXd y = B_ * (D_.asDiagonal() * z);
      const Eigen::VectorXd x = mean_ + sigma_ * y;
      raw_.push_back(x);
      Point p(static_cast<std::size_t>(n_));
      for (int i = 0; i < n_; ++i) p[static_cast<std::size_t>(i)] = std::clamp(x(i), 0.0, 1.0);
      out.push_back(std::move(p));
    }
    return out;
  }

  void tell(const std::vector<Point>& x, const std::vector<double>& f) override {
    const std::size_t m = std::min(x.size(), raw_.size());
    if (m < static_cast<std::size_t>(lambda_)) return;  // partial generation: budget spent, nothing to learn
    std::vector<double> pen(m);
    for (std::size_t k = 0; k < m; ++k) {
      double d2 = 0.0;
      for (int i = 0; i < n_; ++i) {
        const double e = raw_[k](i) - x[k][static_cast<std::size_t>(i)];
        d2 += e * e;
      }
      pen[k] = f[k] + d2;
      if (f[k] < best_) {
        best_ = f[k];
        stall_ = 0;
      }
    }
    std::vector<std::size_t> idx(m);
    std::iota(idx.begin(), idx.end(), std::size_t{0});
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return pen[a] < pen[b]; });
    const Eigen::VectorXd old = mean_;
    Eigen::VectorXd nm = Eigen::VectorXd::Zero(n_);
    for (int i = 0; i < mu_; ++i) nm += w_(i) * raw_[idx[static_cast<std::size_t>(i)]];
    mean_ = nm;
    const Eigen::VectorXd dm = (mean_ - old) / sigma_;
    const Eigen::MatrixXd invsqrtC = B_ * D_.cwiseInverse().asDiagonal() * B_.transpose();
    ps_ = (1 - cs_) * ps_ + std::sqrt(cs_ * (2 - cs_) * mueff_) * (invsqrtC * dm);
    ++gen_;
    const double psn = ps_.norm() / std::sqrt(1 - std::pow(1 - cs_, 2.0 * gen_)) / chiN_;
    const bool hsig = psn < 1.4 + 2.0 / (n_ + 1);
    pc_ = (1 - cc_) * pc_ + (hsig ? std::sqrt(cc_ * (2 - cc_) * mueff_) : 0.0) * dm;
    Eigen::MatrixXd art(n_, mu_);
    for (int i = 0; i < mu_; ++i) art.col(i) = (raw_[idx[static_cast<std::size_t>(i)]] - old) / sigma_;
    C_ = (1 - c1_ - cmu_) * C_ + c1_ * (pc_ * pc_.transpose() + (hsig ? 0.0 : cc_ * (2 - cc_)) * C_) +
         cmu_ * art * w_.asDiagonal() * art.transpose();
    sigma_ *= std::exp((cs_ / damps_) * (ps_.norm() / chiN_ - 1));
    sigma_ = std::min(sigma_, 1.0);
    C_ = 0.5 * (C_ + C_.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C_);
    B_ = es.eigenvectors();
    D_ = es.eigenvalues().cwiseMax(1e-20).cwiseSqrt();
    ++stall_;
    const double cond = D_.maxCoeff() / D_.minCoeff();
    const int stall_limit = 10 + static_cast<int>(std::ceil(30.0 * n_ / lambda_));
    if (sigma_ * D_.maxCoeff() < 1e-7 || cond > 1e7 || stall_ > stall_limit) start(lambda_ * 2, false);
  }

  std::string name() const override { return "cmaes"; }

 private:
  void start(int lambda, bool first) {
    lambda_ = std::min(lambda, 16 * lambda0_);
    mu_ = lambda_ / 2;
    w_.resize(mu_);
    for (int i = 0; i < mu_; ++i) w_(i) = std::log(mu_ + 0.5) - std::log(i + 1.0);
    w_ /= w_.sum();
    mueff_ = 1.0 / w_.squaredNorm();
    const double n = n_;
    cc_ = (4 + mueff_ / n) / (n + 4 + 2 * mueff_ / n);
    cs_ = (mueff_ + 2) / (n + mueff_ + 5);
    c1_ = 2 / ((n + 1.3) * (n + 1.3) + mueff_);
    cmu_ = std::min(1 - c1_, 2 * (mueff_ - 2 + 1 / mueff_) / ((n + 2) * (n + 2) + mueff_));
    damps_ = 1 + 2 * std::max(0.0, std::sqrt((mueff_ - 1) / (n + 1)) - 1) + cs_;
    chiN_ = std::sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n));
    mean_ = Eigen::VectorXd(n_);
    for (int i = 0; i < n_; ++i) mean_(i) = first ? 0.5 : rng_.uniform();
    sigma_ = 0.3;
    B_ = Eigen::MatrixXd::Identity(n_, n_);
    D_ = Eigen::VectorXd::Ones(n_);
    C_ = Eigen::MatrixXd::Identity(n_, n_);
    pc_ = Eigen::VectorXd::Zero(n_);
    ps_ = Eigen::VectorXd::Zero(n_);
    gen_ = 0;
    stall_ = 0;
    best_ = std::numeric_limits<double>::infinity();
  }

  int n_;
  Rng rng_;
  int lambda0_ = 0, lambda_ = 0, mu_ = 0, gen_ = 0, stall_ = 0;
  Eigen::VectorXd w_, mean_, pc_, ps_, D_;
  Eigen::MatrixXd B_, C_;
  double mueff_ = 0, cc_ = 0, cs_ = 0, c1_ = 0, cmu_ = 0, damps_ = 0, chiN_ = 0, sigma_ = 0.3;
  double best_ = std::numeric_limits<double>::infinity();
  std::vector<Eigen::VectorXd> raw_;
};

}  // namespace

std::unique_ptr<Search> make_cmaes_search(std::size_t dim, std::uint64_t seed) {
  return std::make_unique<CmaesSearch>(dim, seed);
}
}  // namespace finhil::falsify
