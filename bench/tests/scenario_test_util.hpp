#pragma once
// Helpers for the scenario tests: a temporary directory with a plant card, and text positions.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace finhil::bench::test {

namespace fs = std::filesystem;

/// A fresh directory under the system temp dir holding a copy of the reference plant card as card.yaml.
class TempSuiteDir {
 public:
  TempSuiteDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("finhil_scn_") + info->test_suite_name() + "_" + info->name();
    for (auto& c : name)
      if (c == '/') c = '_';
    dir_ = fs::temp_directory_path() / name;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::copy_file(fs::path(FINHIL_SOURCE_DIR) / "config/plant/reference_fin.yaml", dir_ / "card.yaml");
  }
  ~TempSuiteDir() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  [[nodiscard]] const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

/// 1-based line and column of the first occurrence of `needle` in `text` (occurrence `nth`, 0-based).
inline std::pair<int, int> pos_of(const std::string& text, const std::string& needle, int nth = 0) {
  std::size_t at = std::string::npos, from = 0;
  for (int i = 0; i <= nth; ++i) {
    at = text.find(needle, from);
    if (at == std::string::npos) return {-1, -1};
    from = at + 1;
  }
  int line = 1, col = 1;
  for (std::size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

}  // namespace finhil::bench::test
