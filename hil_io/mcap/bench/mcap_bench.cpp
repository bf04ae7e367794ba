// finhil::mcap writer throughput (Google Benchmark): messages like run.mcap's (a 120-byte CDR sample and a
// 200-byte JSON row per control tick), to an in-memory stream, uncompressed and zstd. The run-level cost
// (write_run_mcap on real records) is in run.json "mcap" and tools/mcap-check/overhead.sh.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "finhil/mcap/writer.hpp"

namespace {

void write_ticks(benchmark::State& state, finhil::mcap::Compression c) {
  const auto ticks = static_cast<std::uint64_t>(state.range(0));
  std::mt19937_64 rng(42);
  std::vector<std::uint8_t> cdr(120);
  std::uint64_t bytes = 0;
  for (auto _ : state) {
    std::ostringstream os;
    finhil::mcap::WriterOptions o;
    o.compression = c;
    finhil::mcap::Writer w(os, o);
    const auto s = w.add_schema("finhil::msg::TruthSample", "omgidl", "module finhil { };");
    const auto ch_cdr = w.add_channel(s, "/finhil/truth", "cdr");
    const auto ch_json = w.add_channel(0, "/timeseries", "json");
    char row[256];
    for (std::uint64_t k = 0; k < ticks; ++k) {
      for (auto& b : cdr) b = static_cast<std::uint8_t>(rng() & 0x3F);  // sample-like: partly redundant bytes
      const int n = std::snprintf(row, sizeof row, R"({"t_s":%.17g,"u_c_V":%.17g,"theta_m_rad":%.17g,"flags":0})",
                                  1e-3 * static_cast<double>(k), std::sin(1e-3 * static_cast<double>(k)),
                                  static_cast<double>(rng() % 100000) * 1e-5);
      w.write(ch_cdr, k * 1000000, k * 1000000, cdr);
      w.write(ch_json, k * 1000000, k * 1000000, std::string_view(row, static_cast<std::size_t>(n)));
    }
    w.close();
    bytes = w.bytes_written();
    benchmark::DoNotOptimize(os);
  }
  state.counters["file_bytes"] = static_cast<double>(bytes);
  state.counters["ticks_per_s"] = benchmark::Counter(static_cast<double>(ticks), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_McapWriteUncompressed(benchmark::State& s) { write_ticks(s, finhil::mcap::Compression::kNone); }
void BM_McapWriteZstd(benchmark::State& s) {
  if (!finhil::mcap::zstd_available()) {
    s.SkipWithError("built without libzstd");
    return;
  }
  write_ticks(s, finhil::mcap::Compression::kZstd);
}
BENCHMARK(BM_McapWriteUncompressed)->Arg(10000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_McapWriteZstd)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
