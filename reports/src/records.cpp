#include "finhil/reports/records.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

namespace finhil::reports {

namespace fs = std::filesystem;

const std::vector<double>* Table::find(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &columns[i];
  return nullptr;
}

bool Table::available(std::string_view name) const {
  const auto* c = find(name);
  if (c == nullptr) return false;
  return std::any_of(c->begin(), c->end(), [](double v) { return !std::isnan(v); });
}

std::vector<double> Table::get_or_nan(std::string_view name) const {
  if (const auto* c = find(name)) return *c;
  return std::vector<double>(rows, kNaN);
}

namespace {

std::string where(const std::string& file, std::size_t line, std::size_t col) {
  std::ostringstream o;
  o << file << ":" << line << ":" << col << ": ";
  return o.str();
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool parse_number(std::string_view s, double& out) {
  if (s.empty()) {
    out = kNaN;
    return true;
  }
  std::string_view body = s;
  if (body.front() == '+') body.remove_prefix(1);
  const char* first = body.data();
  const char* last = body.data() + body.size();
  auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) {
    // Denormal underflow or overflow: fall back to strtod semantics (±0 / ±inf).
    std::string tmp(body);
    out = std::strtod(tmp.c_str(), nullptr);
    return true;
  }
  return ec == std::errc() && ptr == last;
}

}  // namespace

std::string current_column_name(std::string_view name) {
  // Records before the controller internals and the true uncertainty carried their units (docs/records.md).
  static constexpr std::pair<std::string_view, std::string_view> kRenamed[] = {
      {"mu", "mu_au"}, {"p", "p_V"}, {"rho", "rho_V"}, {"e_true", "e_true_V"}};
  for (const auto& [old_name, now] : kRenamed)
    if (name == old_name) return std::string(now);
  return std::string(name);
}

Table parse_csv(std::string_view text, const std::string& file_label) {
  Table t;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  bool header_done = false;
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF && static_cast<unsigned char>(text[1]) == 0xBB &&
      static_cast<unsigned char>(text[2]) == 0xBF)
    pos = 3;  // UTF-8 BOM
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty()) continue;  // blank lines (e.g. trailing) carry nothing
    // Split on commas, remembering each field's 1-based character column.
    std::vector<std::pair<std::string_view, std::size_t>> fields;
    std::size_t fstart = 0;
    for (std::size_t i = 0; i <= line.size(); ++i) {
      if (i == line.size() || line[i] == ',') {
        fields.emplace_back(line.substr(fstart, i - fstart), fstart + 1);
        fstart = i + 1;
      }
    }
    if (!header_done) {
      if (!line.empty() && line.front() == '#') continue;  // comment lines before the header
      std::set<std::string> seen;
      for (auto& [f, col] : fields) {
        std::string name = current_column_name(trim(f));
        if (name.empty()) throw RecordError(where(file_label, line_no, col) + "empty column name in header");
        if (!seen.insert(name).second)
          throw RecordError(where(file_label, line_no, col) + "duplicate column '" + name + "' in header");
        t.names.push_back(name);
      }
      t.columns.resize(t.names.size());
      header_done = true;
      continue;
    }
    if (fields.size() != t.names.size()) {
      std::ostringstream o;
      o << where(file_label, line_no, fields.size() > t.names.size() ? fields[t.names.size()].second : line.size() + 1)
        << "row has " << fields.size() << " fields, header has " << t.names.size();
      throw RecordError(o.str());
    }
    for (std::size_t c = 0; c < fields.size(); ++c) {
      double v = 0.0;
      const std::string_view cell = trim(fields[c].first);
      if (!parse_number(cell, v))
        throw RecordError(where(file_label, line_no, fields[c].second) + "column '" + t.names[c] +
                          "': cannot parse '" + std::string(cell) + "' as a number");
      t.columns[c].push_back(v);
    }
    ++t.rows;
    t.line_of_row.push_back(line_no);
  }
  if (!header_done) throw RecordError(file_label + ":1:1: empty file (no header row)");
  return t;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RecordError(file.string() + ": cannot open (missing or unreadable)");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw RecordError(file.string() + ": read error");
  return ss.str();
}

Table read_csv(const fs::path& file) { return parse_csv(read_text(file), file.string()); }

nlohmann::json parse_json(std::string_view text, const std::string& file_label) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based byte offset of the error; turn it into line:col.
    std::size_t byte = e.byte == 0 ? 0 : e.byte - 1;
    if (byte > text.size()) byte = text.size();
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < byte; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string msg = e.what();
    const auto p = msg.find("parse error");
    if (p != std::string::npos) msg = msg.substr(p);
    throw RecordError(where(file_label, line, col) + "invalid JSON: " + msg);
  }
}

nlohmann::json read_json(const fs::path& file) { return parse_json(read_text(file), file.string()); }

std::vector<fs::path> find_run_dirs(const std::vector<fs::path>& roots) {
  std::set<fs::path> found;
  for (const auto& root : roots) {
    std::error_code ec;
    if (!fs::is_directory(root, ec)) throw RecordError(root.string() + ": not a directory");
    const fs::path canon = fs::weakly_canonical(root, ec);
    if (fs::is_regular_file(canon / "run.json")) {
      found.insert(canon);
    }
    for (auto it = fs::recursive_directory_iterator(canon, fs::directory_options::skip_permission_denied, ec);
         it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (ec) break;
      if (it->is_regular_file(ec) && it->path().filename() == "run.json") found.insert(it->path().parent_path());
    }
  }
  return {found.begin(), found.end()};
}

}  // namespace finhil::reports
