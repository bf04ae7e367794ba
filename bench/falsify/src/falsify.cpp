// The search driver of `finhil bench falsify` (issue 10).
#include "finhil/falsify/falsify.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "finhil/falsify/search.hpp"

namespace finhil::falsify {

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
  if (space.can_loss_max)
    throw std::invalid_argument(space.file + ":" + std::to_string(space.line) + ":" + std::to_string(space.column) +
                                ": search.can_loss: the in-process loop has no CAN bus, so frame loss cannot be searched "
                                "in process; search it with a monte_carlo sweep on the bench (finhil bench run)");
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
  const auto t0 = std::chrono::steady_clock::now();
  double best = kNaN;
  while (R.records.size() < opt.budget) {
    const std::size_t left = opt.budget - R.records.size();
    std::vector<Point> batch = algo->ask(left);
    if (batch.size() > left) batch.resize(left);
    std::vector<Record> recs(batch.size());
    std::atomic<std::size_t> next{0};
    auto worker = [&]() {
      for (std::size_t k = next++; k < batch.size(); k = next++) {
        Record& rc = recs[k];
        rc.unit = batch[k];
        rc.x = to_physical(R.dims, batch[k]);
        const auto w0 = std::chrono::steady_clock::now();
        const bench::RunSpec run = bench::apply_search_point(base, space, rc.x);
        rc.ev = ev.evaluate(run);
        rc.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      }
    };
    const unsigned nt = std::min<unsigned>(R.jobs, static_cast<unsigned>(batch.size()));
    if (nt <= 1) {
      worker();
    } else {
      std::vector<std::thread> th;
      for (unsigned i = 0; i < nt; ++i) th.emplace_back(worker);
      for (auto& t : th) t.join();
    }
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
