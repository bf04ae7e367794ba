// finhil_rt_bench — measure the real-time runtime on this machine; prints one JSON object on stdout.
//
//   finhil_rt_bench --period-us 1000 --seconds 10 [--fifo [--priority 80]] [--mlock] [--cpu 1]
//                   [--timer-slack-ns 1] [--workload-us 20] [--spsc-items 2000000] [--out result.json] [--validate]
//
// The loop is a PeriodicLoop on CLOCK_MONOTONIC (clock_nanosleep TIMER_ABSTIME). Each cycle runs a dummy
// controller-sized workload (a fixed number of 6-state matrix-vector updates calibrated to --workload-us)
// and pushes one telemetry sample into an SpscRing drained at 50 Hz by an rt::Publisher whose callback
// serialises the batch (stand-in for the DDS write). After the loop: SPSC push/pop costs.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <span>
#include <thread>
#include <vector>

#include "finhil/hil_io/rt/runtime.hpp"

namespace rt = finhil::hil_io::rt;
using json = nlohmann::ordered_json;

namespace {

struct TelemetrySample {
  std::uint64_t tick;
  std::int64_t t_ns;
  std::int64_t lateness_ns;
  std::int64_t compute_ns;
  std::array<double, 6> x;
};

// Dummy controller workload: `iters` updates x ← A x + b u (6 states), deterministic.
struct Workload {
  std::array<double, 36> A{};
  std::array<double, 6> x{};
  std::uint32_t iters = 1;
  Workload() {
    for (std::size_t i = 0; i < 6; ++i)
      for (std::size_t j = 0; j < 6; ++j) A[i * 6 + j] = (i == j ? 0.9 : 0.01 * static_cast<double>(i + 1) / static_cast<double>(j + 2));
  }
  void run(double u) noexcept {
    for (std::uint32_t k = 0; k < iters; ++k) {
      std::array<double, 6> y{};
      for (std::size_t i = 0; i < 6; ++i) {
        double s = 0.0;
        for (std::size_t j = 0; j < 6; ++j) s += A[i * 6 + j] * x[j];
        y[i] = s + 0.001 * u;
      }
      x = y;
    }
  }
};

std::uint32_t calibrate(Workload& w, double target_us) {
  if (target_us <= 0.0) return 0;
  w.iters = 1000;
  const auto t0 = rt::monotonic_ns();
  for (int r = 0; r < 20; ++r) w.run(1.0);
  const double per_iter_ns = static_cast<double>(rt::monotonic_ns() - t0) / (20.0 * 1000.0);
  return static_cast<std::uint32_t>(std::max(1.0, target_us * 1000.0 / per_iter_ns));
}

double us(std::int64_t ns) { return static_cast<double>(ns) / 1000.0; }

json hist_json_us(const rt::HistogramSummary& s) {
  return json{{"count", s.count}, {"min", us(s.min_ns)},   {"p50", us(s.p50_ns)},   {"p90", us(s.p90_ns)},
              {"p99", us(s.p99_ns)}, {"p999", us(s.p999_ns)}, {"max", us(s.max_ns)}, {"mean", s.mean_ns / 1000.0}};
}

json spsc_bench(std::uint64_t items) {
  json out;
  // (a) Single thread, uncontended: push then pop pairs; then push-only and pop-only sweeps on a big ring.
  {
    rt::SpscRing<TelemetrySample> ring(1024);
    TelemetrySample s{};
    TelemetrySample o{};
    std::uint64_t check = 0;
    const auto t0 = rt::monotonic_ns();
    for (std::uint64_t i = 0; i < items; ++i) {
      s.tick = i;
      ring.push(s);
      ring.pop(o);
      check += o.tick;
    }
    const auto dt = rt::monotonic_ns() - t0;
    out["single_thread_push_pop_pair_ns"] = static_cast<double>(dt) / static_cast<double>(items);
    out["single_thread_check"] = check == items * (items - 1) / 2;
  }
  {
    constexpr std::size_t kCap = std::size_t{1} << 16;
    rt::SpscRing<TelemetrySample> ring(kCap);
    TelemetrySample s{};
    TelemetrySample o{};
    std::int64_t push_ns = 0;
    std::int64_t pop_ns = 0;
    std::uint64_t n = 0;
    for (std::uint64_t done = 0; done < items; done += kCap) {
      const auto t0 = rt::monotonic_ns();
      for (std::size_t i = 0; i < kCap; ++i) {
        s.tick = i;
        ring.push(s);
      }
      const auto t1 = rt::monotonic_ns();
      for (std::size_t i = 0; i < kCap; ++i) ring.pop(o);
      const auto t2 = rt::monotonic_ns();
      push_ns += t1 - t0;
      pop_ns += t2 - t1;
      n += kCap;
    }
    out["push_ns"] = static_cast<double>(push_ns) / static_cast<double>(n);
    out["pop_ns"] = static_cast<double>(pop_ns) / static_cast<double>(n);
  }
  // (b) Two threads: producer pushes (spins when full), consumer pops; ns per item transferred.
  {
    rt::SpscRing<TelemetrySample> ring(1024);
    std::atomic<bool> go{false};
    std::uint64_t push_spins = 0;
    std::thread prod([&] {
      while (!go.load(std::memory_order_acquire)) {
      }
      TelemetrySample s{};
      for (std::uint64_t i = 0; i < items; ++i) {
        s.tick = i;
        while (!ring.push(s)) ++push_spins;
      }
    });
    std::uint64_t next = 0;
    bool in_order = true;
    TelemetrySample o{};
    const auto t0 = rt::monotonic_ns();
    go.store(true, std::memory_order_release);
    while (next < items) {
      if (ring.pop(o)) {
        in_order = in_order && o.tick == next;
        ++next;
      }
    }
    const auto dt = rt::monotonic_ns() - t0;
    prod.join();
    out["two_thread_ns_per_item"] = static_cast<double>(dt) / static_cast<double>(items);
    out["two_thread_in_order"] = in_order;
    out["two_thread_full_ring_retries"] = push_spins;  // pushes refused because the consumer lagged
  }
  out["items"] = items;
  out["sample_bytes"] = sizeof(TelemetrySample);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"finhil_rt_bench: 1 kHz PeriodicLoop lateness + SPSC costs, JSON on stdout"};
  double period_us = 1000.0;
  double seconds = 10.0;
  bool fifo = false;
  int priority = 80;
  bool mlock = false;
  std::vector<int> cpus;
  double workload_us = 20.0;
  std::uint64_t spsc_items = 2'000'000;
  unsigned long timer_slack_ns = 1;
  std::string out_path;
  bool validate = false;
  app.add_option("--period-us", period_us, "cycle period [µs]")->check(CLI::Range(10.0, 1e6));
  app.add_option("--seconds", seconds, "duration of the loop [s]")->check(CLI::Range(0.01, 86400.0));
  app.add_flag("--fifo", fifo, "run the cycle thread SCHED_FIFO (graceful fallback if refused)");
  app.add_option("--priority", priority, "SCHED_FIFO priority with --fifo")->check(CLI::Range(1, 99));
  app.add_flag("--mlock", mlock, "mlockall(MCL_CURRENT|MCL_FUTURE) + prefault 256 KiB stack");
  app.add_option("--cpu", cpus, "pin the cycle thread to these CPUs");
  app.add_option("--timer-slack-ns", timer_slack_ns, "PR_SET_TIMERSLACK of the cycle thread (0 = leave the "
                 "50 µs default)");
  app.add_option("--workload-us", workload_us, "dummy compute per cycle [µs]")->check(CLI::Range(0.0, 1e5));
  app.add_option("--spsc-items", spsc_items, "items for the SPSC micro-measurement (0 = skip)");
  app.add_option("--out", out_path, "also write the JSON to this file");
  app.add_flag("--validate", validate, "exit 1 unless the run produced a complete result (for CTest)");
  CLI11_PARSE(app, argc, argv);

  const std::atomic<bool>& stop = rt::install_stop_signal_handlers();
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_us * 1000.0));

  // The cycle runs on its own thread (like a node: main thread = setup/non-RT, cycle thread = RT).
  rt::RealtimeReport rt_report;
  rt::ThreadSchedInfo sched;
  rt::CycleStatsSummary summary{};
  rt::RunResult result = rt::RunResult::kMaxCycles;
  std::int64_t wall_ns = 0;
  std::uint32_t iters = 0;

  rt::SpscRing<TelemetrySample> ring(4096);
  std::uint64_t published = 0;
  std::vector<unsigned char> wire;
  wire.reserve(1 << 20);
  rt::Publisher pub(std::chrono::milliseconds(20), "rtbench-pub");
  pub.add_channel<TelemetrySample>(
      "telemetry", ring,
      [&](std::span<const TelemetrySample> batch) {
        wire.clear();
        const auto* p = reinterpret_cast<const unsigned char*>(batch.data());
        wire.insert(wire.end(), p, p + batch.size_bytes());  // stand-in for serialise + DDS write
        published += batch.size();
      },
      512);
  pub.start();

  std::thread cycle_thread([&] {
    rt::RealtimeOptions o;
    o.fifo_priority = fifo ? priority : 0;
    o.cpus = cpus;
    o.lock_memory = mlock;
    o.prefault_stack_bytes = mlock ? 256 * 1024 : 0;
    o.timer_slack_ns = timer_slack_ns;
    rt_report = rt::configure_realtime(o);
    sched = rt::current_thread_sched();

    Workload w;
    iters = calibrate(w, workload_us);
    w.iters = iters;
    rt::MonotonicClock clock;
    rt::LoopConfig cfg;
    cfg.period_ns = period_ns;
    cfg.max_cycles = static_cast<std::uint64_t>(std::llround(seconds * 1e9 / static_cast<double>(period_ns)));
    rt::PeriodicLoop loop(cfg, clock);
    const auto t0 = rt::monotonic_ns();
    result = loop.run(
        [&](const rt::CycleInfo& c) {
          if (iters > 0) w.run(std::sin(static_cast<double>(c.t_ns) * 1e-9));
          TelemetrySample s{c.tick, c.t_ns, c.lateness_ns, clock.now_ns() - c.wake_ns, w.x};
          ring.push(s);
          return rt::CycleAction::kContinue;
        },
        &stop);
    wall_ns = rt::monotonic_ns() - t0;
    summary = loop.summary();
  });
  cycle_thread.join();
  pub.stop();

  json j;
  j["bench"] = "finhil_rt_bench";
  j["config"] = {{"period_us", period_us},     {"seconds", seconds},  {"fifo", fifo},
                 {"priority", fifo ? priority : 0}, {"mlock", mlock}, {"cpus", cpus}, {"timer_slack_ns", timer_slack_ns},
                 {"workload_us", workload_us}, {"workload_iters", iters}};
  j["realtime_setup"] = json::parse(rt_report.to_json());
  j["cycle_thread"] = {{"policy", sched.policy}, {"priority", sched.priority}, {"cpus", sched.cpus}};
  j["result"] = rt::to_string(result);
  j["cycles"] = summary.cycles;
  j["wall_s"] = static_cast<double>(wall_ns) * 1e-9;
  j["deadline_misses"] = summary.deadline_misses;
  j["overruns"] = summary.overruns;
  j["late_wakeups"] = summary.late_wakeups;
  j["skipped_ticks"] = summary.skipped_ticks;
  j["miss_threshold_us"] = static_cast<double>(period_ns / 2) / 1000.0;
  j["lateness_us"] = hist_json_us(summary.lateness);
  j["compute_us"] = hist_json_us(summary.compute);
  const auto pst = pub.stats();
  j["publisher"] = {{"published", published},
                    {"dropped", pub.dropped()},
                    {"batches", pst.at(0).batches},
                    {"max_backlog", pst.at(0).max_backlog},
                    {"wakeups", pub.wakeups()}};
  j["rss_mib"] = rt::rss_mib();
  j["peak_rss_mib"] = static_cast<double>(rt::peak_rss_bytes()) / (1024.0 * 1024.0);
  if (spsc_items > 0 && !stop.load()) j["spsc"] = spsc_bench(spsc_items);

  const std::string text = j.dump(2);
  std::cout << text << std::endl;
  if (!out_path.empty()) {
    std::ofstream f(out_path);
    if (!f) {
      std::cerr << "finhil_rt_bench: cannot write --out " << out_path << "\n";
      return 2;
    }
    f << text << "\n";
  }
  if (validate) {
    const json back = json::parse(text);
    const bool ok = back.at("cycles").get<std::uint64_t>() > 0 && back.at("lateness_us").at("count") > 0 &&
                    back.at("publisher").at("published").get<std::uint64_t>() +
                            back.at("publisher").at("dropped").get<std::uint64_t>() ==
                        back.at("cycles").get<std::uint64_t>() &&
                    (spsc_items == 0 || (back.at("spsc").at("two_thread_in_order").get<bool>() &&
                                         back.at("spsc").at("single_thread_check").get<bool>()));
    if (!ok) {
      std::cerr << "finhil_rt_bench: --validate: incomplete or inconsistent result\n";
      return 1;
    }
  }
  return 0;
}
