// finhil::reports — the report's metadata: the build (version, git revision), the host, the time, the command.
#include <unistd.h>

#include <ctime>
#include <fstream>
#include <iterator>

#include "finhil/reports/report.hpp"

namespace finhil::reports {
namespace detail {
const char* git_revision() noexcept;   // generated at build time (reports/build_info.cmake)
const char* finhil_version() noexcept;
}  // namespace detail

Metadata current_metadata() {
  Metadata m;
  m.finhil_version = detail::finhil_version();
  m.git_revision = detail::git_revision();
  char host[256] = "localhost";
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  m.host = host;
  char stamp[32] = "";
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  if (gmtime_r(&now, &utc) != nullptr) std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", &utc);
  m.date_utc = stamp;
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  const std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (std::size_t i = 0, j; i < raw.size(); i = j + 1) {  // NUL-separated; words with spaces quoted
    j = raw.find('\0', i);
    if (j == std::string::npos) j = raw.size();
    std::string w = raw.substr(i, j - i);
    if (w.find_first_of(" \t'\"") != std::string::npos) w = "'" + w + "'";
    m.command_line += (m.command_line.empty() ? "" : " ") + w;
  }
  return m;
}

nlohmann::json to_json(const Metadata& m) {
  return {{"finhil_version", m.finhil_version}, {"git_revision", m.git_revision}, {"host", m.host},
          {"date_utc", m.date_utc},             {"command_line", m.command_line}, {"dds", m.dds},
          {"can", m.can}};
}

}  // namespace finhil::reports
