// Google Benchmark micro-benchmarks of the real-time runtime primitives.
#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>
#include <memory>

#include "finhil/hil_io/rt/histogram.hpp"
#include "finhil/hil_io/rt/spsc_ring.hpp"

namespace rt = finhil::hil_io::rt;

namespace {
struct Sample {
  std::uint64_t tick;
  std::array<double, 7> x;
};

void BM_SpscPushPop(benchmark::State& state) {
  rt::SpscRing<Sample> ring(1024);
  Sample s{};
  Sample o{};
  for (auto _ : state) {
    ring.push(s);
    ring.pop(o);
    benchmark::DoNotOptimize(o);
    ++s.tick;
  }
}
BENCHMARK(BM_SpscPushPop);

void BM_SpscPushFull(benchmark::State& state) {  // the drop path (ring full)
  rt::SpscRing<Sample> ring(2);
  Sample s{};
  ring.push(s);
  ring.push(s);
  for (auto _ : state) benchmark::DoNotOptimize(ring.push(s));
}
BENCHMARK(BM_SpscPushFull);

void BM_HistogramRecord(benchmark::State& state) {
  auto h = std::make_unique<rt::LogLinearHistogram>();
  std::int64_t v = 12345;
  for (auto _ : state) {
    h->record(v);
    v = (v * 1103515245 + 12345) & 0xFFFFFF;
  }
  benchmark::DoNotOptimize(h->count());
}
BENCHMARK(BM_HistogramRecord);

void BM_HistogramP99(benchmark::State& state) {
  auto h = std::make_unique<rt::LogLinearHistogram>();
  for (std::int64_t i = 0; i < 100000; ++i) h->record((i * 7919) % 2'000'000);
  for (auto _ : state) benchmark::DoNotOptimize(h->percentile(0.99));
}
BENCHMARK(BM_HistogramP99);
}  // namespace

BENCHMARK_MAIN();
