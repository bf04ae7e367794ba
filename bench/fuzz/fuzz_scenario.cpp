// libFuzzer target: the scenario suite loader on arbitrary bytes (docs/reliability.md). The input is written to
// a suite file next to a copy of the reference plant card; load_suite must either return a suite or throw
// ScenarioError — no crash, no sanitizer report, no other exception, bounded time and memory.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "finhil/bench/scenario.hpp"

namespace {
std::filesystem::path work_dir() {
  static const std::filesystem::path d = [] {
    const char* t = std::getenv("TMPDIR");
    std::filesystem::path p = std::filesystem::path(t && *t ? t : "/tmp") / ("finhil-fuzz-scenario-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p / "data");
    const char* root = std::getenv("FINHIL_SOURCE_DIR");
    const std::filesystem::path src = std::filesystem::path(root && *root ? root : ".");
    std::error_code ec;
    std::filesystem::copy_file(src / "config/plant/reference_fin.yaml", p / "card.yaml",
                               std::filesystem::copy_options::overwrite_existing, ec);
    std::ofstream(p / "data/ok.csv") << "t_s,value_deg\n0,0\n0.5,2\n1,0\n";
    return p;
  }();
  return d;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path suite = work_dir() / "suite.yaml";
  {
    std::ofstream out(suite, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  finhil::bench::LoadOptions o;
  o.max_runs = 2000;  // bounded work per input (the cap itself is part of what is fuzzed)
  try {
    const finhil::bench::Suite s = finhil::bench::load_suite(suite.string(), o);
    (void)s.runs.size();
  } catch (const finhil::bench::ScenarioError&) {
  }
  return 0;
}
