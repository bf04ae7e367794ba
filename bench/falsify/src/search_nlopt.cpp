// nlopt:ALG — a derivative-free method of NLopt (libnlopt-cxx-dev) behind the ask/tell interface.
// NLopt drives its objective by callback, so the optimiser runs in its own thread: the callback hands the point
// out (ask) and blocks until its value comes back (tell). Strict hand-over (one point at a time), so the sequence
// of points depends only on the seed and the told values, never on thread timing. Budget = maxeval (the first
// ask's max_n). When the optimiser stops before the budget (a local method converged, DIRECT's rectangles are
// exhausted), it is restarted with the evaluations left — from a seeded random start for the local methods.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlopt.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "finhil/falsify/search.hpp"

namespace finhil::falsify {
namespace {

struct Algo {
  const char* name;
  nlopt::algorithm id;
  bool local;
};
// The derivative-free methods that need only bounds (no constraints, no sub-optimiser).
constexpr Algo kAlgos[] = {
    {"GN_DIRECT", nlopt::GN_DIRECT, false},         {"GN_DIRECT_L", nlopt::GN_DIRECT_L, false},
    {"GN_DIRECT_L_RAND", nlopt::GN_DIRECT_L_RAND, false}, {"GN_CRS2_LM", nlopt::GN_CRS2_LM, false},
    {"GN_ISRES", nlopt::GN_ISRES, false},           {"GN_ESCH", nlopt::GN_ESCH, false},
    {"LN_BOBYQA", nlopt::LN_BOBYQA, true},          {"LN_NELDERMEAD", nlopt::LN_NELDERMEAD, true},
    {"LN_SBPLX", nlopt::LN_SBPLX, true},            {"LN_COBYLA", nlopt::LN_COBYLA, true},
};

const Algo* find_algo(const std::string& alg) {
  for (const Algo& a : kAlgos)
    if (alg == a.name) return &a;
  return nullptr;
}

class NloptSearch final : public Search {
 public:
  NloptSearch(const Algo& a, std::size_t n, std::uint64_t seed) : algo_(a), n_(n), seed_(seed), rng_(seed ^ 0x4E4C4F50ull) {}
  NloptSearch(const NloptSearch&) = delete;
  NloptSearch& operator=(const NloptSearch&) = delete;
  ~NloptSearch() override {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    if (th_.joinable()) th_.join();
  }

  std::vector<Point> ask(std::size_t max_n) override {
    if (max_n == 0) return {};
    std::unique_lock<std::mutex> lk(mu_);
    for (int attempt = 0; !has_point_; ++attempt) {
      if (!running_) {
        // Not started yet, or the optimiser returned before the budget: (re)start it with what is left.
        if (attempt > 1) throw std::runtime_error("nlopt:" + std::string(algo_.name) + ": " + error_);
        lk.unlock();
        if (th_.joinable()) th_.join();
        start(max_n);
        lk.lock();
      }
      cv_.wait(lk, [this] { return has_point_ || !running_; });
    }
    return {point_};
  }

  void tell(const std::vector<Point>& x, const std::vector<double>& f) override {
    if (x.empty() || f.empty()) return;
    {
      std::lock_guard<std::mutex> lk(mu_);
      if (!has_point_) return;
      value_ = f[0];
      has_point_ = false;
      has_value_ = true;
    }
    cv_.notify_all();
  }

  std::string name() const override { return std::string("nlopt:") + algo_.name; }

 private:
  void start(std::size_t maxeval) {
    Point x0(n_, 0.5);
    if (algo_.local && restarts_ > 0)
      for (auto& v : x0) v = rng_.uniform();
    const std::uint64_t seed = seed_ + 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(restarts_);
    ++restarts_;
    {
      std::lock_guard<std::mutex> lk(mu_);
      running_ = true;
      error_ = "the optimiser stopped without asking for a point";
    }
    th_ = std::thread([this, x0, seed, maxeval]() mutable { run(std::move(x0), seed, maxeval); });
  }

  // The optimiser's thread. NLopt's random generator is per thread: seeded here.
  void run(Point x, std::uint64_t seed, std::size_t maxeval) {
    std::string err;
    try {
      nlopt::srand(static_cast<unsigned long>(seed));
      nlopt::opt opt(algo_.id, static_cast<unsigned>(n_));
      opt.set_lower_bounds(std::vector<double>(n_, 0.0));
      opt.set_upper_bounds(std::vector<double>(n_, 1.0));
      opt.set_maxeval(static_cast<int>(std::min<std::size_t>(maxeval, 1u << 30)));
      if (algo_.local) opt.set_initial_step(0.25);
      opt.set_min_objective(&NloptSearch::objective, this);
      double fx = 0.0;
      opt.optimize(x, fx);
    } catch (const nlopt::forced_stop&) {
      err = "stopped";
    } catch (const std::exception& e) {
      err = e.what();  // roundoff_limited and the like end this run; ask() restarts it
    }
    std::lock_guard<std::mutex> lk(mu_);
    running_ = false;
    if (!err.empty()) error_ = err;
    cv_.notify_all();
  }

  static double objective(unsigned n, const double* x, double* /*grad*/, void* self) {
    auto* s = static_cast<NloptSearch*>(self);
    std::unique_lock<std::mutex> lk(s->mu_);
    if (s->stop_) throw nlopt::forced_stop();
    s->point_.assign(x, x + n);
    s->has_point_ = true;
    s->cv_.notify_all();
    s->cv_.wait(lk, [s] { return s->has_value_ || s->stop_; });
    if (s->stop_) throw nlopt::forced_stop();
    s->has_value_ = false;
    return s->value_;
  }

  const Algo& algo_;
  std::size_t n_;
  std::uint64_t seed_;
  Rng rng_;
  int restarts_ = 0;
  std::thread th_;
  std::mutex mu_;
  std::condition_variable cv_;
  Point point_;
  double value_ = 0.0;
  bool has_point_ = false, has_value_ = false, running_ = false, stop_ = false;
  std::string error_;
};

}  // namespace

const std::vector<std::string>& nlopt_algorithm_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const Algo& a : kAlgos) v.emplace_back(a.name);
    return v;
  }();
  return names;
}

std::unique_ptr<Search> make_nlopt_search(const std::string& alg, std::size_t dim, std::uint64_t seed) {
  const Algo* a = find_algo(alg);
  if (a == nullptr) throw std::invalid_argument("--search: got 'nlopt:" + alg + "', expected " + search_names_text());
  return std::make_unique<NloptSearch>(*a, dim, seed);
}

}  // namespace finhil::falsify
