#pragma once
// Reading the on-disk run records (docs/records.md): the CSV time series by header names and the JSON files,
// with errors that name the file, line and column. Pure functions of files; no DDS, no node.
#include <cstddef>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace finhil::reports {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A malformed or missing record. what() is "FILE:LINE:COL: message" (LINE/COL omitted when not known).
class RecordError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The time series: one column of doubles per header name. An empty cell is NaN ("not available").
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::size_t rows = 0;
  std::vector<std::size_t> line_of_row;  // 1-based line number in the file of each data row

  // nullptr if the column is absent.
  const std::vector<double>* find(std::string_view name) const;
  // The column exists and holds at least one available (non-NaN) value.
  bool available(std::string_view name) const;
  // The column, or a column of NaN when absent.
  std::vector<double> get_or_nan(std::string_view name) const;
};

// A timeseries column's current name: the names of older records without units (mu, p, rho, e_true) map to
// mu_au, p_V, rho_V, e_true_V; every other name is itself. parse_csv applies it to the header.
std::string current_column_name(std::string_view name);

// Parse CSV text (comma-separated, first row = header, numbers as printed by %.17g, empty cell = NaN,
// `nan`/`inf` accepted). `file_label` names the file in errors. Throws RecordError.
Table parse_csv(std::string_view text, const std::string& file_label);
Table read_csv(const std::filesystem::path& file);

// Parse a JSON file; syntax errors as RecordError "FILE:LINE:COL: …". Missing file → RecordError.
nlohmann::json read_json(const std::filesystem::path& file);
nlohmann::json parse_json(std::string_view text, const std::string& file_label);

// Whole file as a string; RecordError when it cannot be read.
std::string read_text(const std::filesystem::path& file);

// Every directory under the given roots (a root itself included) that holds a run.json, sorted, unique.
// A root that does not exist → RecordError.
std::vector<std::filesystem::path> find_run_dirs(const std::vector<std::filesystem::path>& roots);

}  // namespace finhil::reports
