// The search driver of `finhil bench falsify`.
#include "finhil/falsify/falsify.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "finhil/falsify/search.hpp"

namespace finhil::falsify {

namespace {

// The -j threads of one search, started once (not per batch): run(n, f) calls f(0..n-1) on the caller's thread
// and the workers (each index once, taken from a shared counter) and returns when all are done. The values are
// written by index, so the thread that computes one does not matter.
class Pool {
 public:
  explicit Pool(unsigned threads) {
    for (unsigned i = 1; i < threads; ++i) th_.emplace_back([this] { work(); });
  }
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;
  ~Pool() {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : th_) t.join();
  }
  template <class F>
  void run(std::size_t n, F&& f) {
    if (th_.empty() || n <= 1) {
      for (std::size_t k = 0; k < n; ++k) f(k);
      return;
    }
    std::function<void(std::size_t)> job = std::forward<F>(f);
    {
      std::lock_guard<std::mutex> lk(mu_);
      job_ = &job;
      n_ = n;
      next_.store(0);
      busy_ = th_.size();
      ++generation_;
    }
    cv_.notify_all();
    drain(job, n);
    std::unique_lock<std::mutex> lk(mu_);
    done_.wait(lk, [this] { return busy_ == 0; });
    job_ = nullptr;
  }

 private:
  void drain(const std::function<void(std::size_t)>& f, std::size_t n) {
    for (std::size_t k = next_++; k < n; k = next_++) f(k);
  }
  void work() {
    std::uint64_t seen = 0;
    for (;;) {
      const std::function<void(std::size_t)>* f = nullptr;
      std::size_t n = 0;
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        f = job_;
        n = n_;
      }
      drain(*f, n);
      std::lock_guard<std::mutex> lk(mu_);
      if (--busy_ == 0) done_.notify_one();
    }
  }
  std::vector<std::thread> th_;
  std::mutex mu_;
  std::condition_variable cv_, done_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  std::size_t n_ = 0, busy_ = 0;
  std::atomic<std::size_t> next_{0};
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

}  // namespace

const char* to_string(Objective o) noexcept { return o == Objective::kCertificate ? "certificate" : "criteria"; }

std::vector<double> to_physical(const std::vector<bench::SearchDim>& dims, const std::vector<double>& u) {
  std::vector<double> x(dims.size());
  for (std::size_t i = 0; i < dims.size(); ++i) {
    const double t = std::clamp(u[i], 0.0, 1.0);
    x[i] = t == 1.0 ? dims[i].hi : dims[i].lo + (dims[i].hi - dims[i].lo) * t;
  }
  return x;
}

Result falsify(const bench::RunSpec& base, const bench::SearchSpace& space, const Evaluator& ev, const Options& opt) {
  if (opt.budget == 0) throw std::invalid_argument("--budget: got '0', expected an integer >= 1 (a budget of 0 runs nothing)");
  if (space.can_loss_max && !ev.on_bench())
    throw std::invalid_argument(space.file + ":" + std::to_string(space.line) + ":" + std::to_string(space.column) +
                                ": search.can_loss: the in-process loop has no CAN bus, so frame loss is searched with "
                                "an evaluator on the bench (finhil bench falsify does so; a plugin cannot be)");
  if (opt.objective == Objective::kCertificate && !ev.has_certificate())
    throw std::invalid_argument("--objective certificate: controller '" + base.plan.controller.name +
                                "' has no certificate; use --objective criteria");
  Result R;
  R.search = opt.search;
  R.objective = opt.objective;
  R.seed = opt.seed;
  R.budget = opt.budget;
  R.jobs = std::max(1u, opt.jobs);
  R.dims = space.dims();
  R.certified_bound_fin_deg = ev.certified_bound_fin_deg();
  auto algo = make_search(opt.search, R.dims.size(), opt.seed);
  Pool pool(R.jobs);
  const auto t0 = std::chrono::steady_clock::now();
  double best = kNaN;
  while (R.records.size() < opt.budget) {
    const std::size_t left = opt.budget - R.records.size();
    std::vector<Point> batch = algo->ask(left);
    if (batch.size() > left) batch.resize(left);
    std::vector<Record> recs(batch.size());
    pool.run(batch.size(), [&](std::size_t k) {
      Record& rc = recs[k];
      rc.unit = batch[k];
      rc.x = to_physical(R.dims, batch[k]);
      const auto w0 = std::chrono::steady_clock::now();
      const bench::RunSpec run = bench::apply_search_point(base, space, rc.x);
      rc.ev = ev.evaluate(run);
      rc.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    });
    std::vector<double> told(batch.size());
    for (std::size_t k = 0; k < recs.size(); ++k) {
      Record& rc = recs[k];
      rc.index = R.records.size();
      if (!rc.ev.ok) {
        rc.counted = false;
        told[k] = 1e3;
      } else if (opt.objective == Objective::kCertificate) {
        rc.robustness = rc.ev.cert_margin;
        rc.counted = !rc.ev.outside_assumptions && std::isfinite(rc.robustness);
        // Outside the assumptions: recorded, never the worst case; told no better than 0 (not a violation).
        told[k] = std::isfinite(rc.robustness) ? (rc.counted ? rc.robustness : std::max(rc.robustness, 0.0)) : 1e3;
        if (rc.ev.outside_assumptions) ++R.outside;
      } else {
        if (rc.ev.criteria.empty())
          throw std::invalid_argument("--objective criteria: scenario '" + base.plan.scenario +
                                      "' has no criterion the in-process loop can evaluate");
        rc.robustness = rc.ev.criteria_margin;
        rc.counted = std::isfinite(rc.robustness);
        told[k] = rc.counted ? rc.robustness : 1e3;
        if (rc.ev.outside_assumptions) ++R.outside;
      }
      if (rc.counted && (!std::isfinite(best) || rc.robustness < best)) {
        best = rc.robustness;
        R.best = static_cast<std::ptrdiff_t>(rc.index);
      }
      if (rc.counted) R.worst_peak_fin_error_deg = std::max(R.worst_peak_fin_error_deg, rc.ev.peak_fin_error_deg);
      R.simulated_s += rc.ev.simulated_s;
      R.best_so_far.push_back(best);
      R.records.push_back(std::move(rc));
    }
    algo->tell(batch, told);
    if (opt.progress) opt.progress(R.records.size(), opt.budget, best);
  }
  R.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  R.falsified = std::isfinite(best) && best < 0.0;
  return R;
}

}  // namespace finhil::falsify
