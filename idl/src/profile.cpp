// Profile file / domain id / partition resolution and ${ENV} substitution.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <finhil/dds/participant.hpp>

#ifndef FINHIL_DDS_SOURCE_PROFILE
#error "FINHIL_DDS_SOURCE_PROFILE must be defined by the build"
#endif
#ifndef FINHIL_DDS_INSTALL_PROFILE
#error "FINHIL_DDS_INSTALL_PROFILE must be defined by the build"
#endif

namespace finhil::dds {
namespace {
const char* env(std::string_view name) { return std::getenv(std::string(name).c_str()); }
}  // namespace

std::string default_source_profile() { return FINHIL_DDS_SOURCE_PROFILE; }
std::string default_install_profile() { return FINHIL_DDS_INSTALL_PROFILE; }

namespace {
std::string beside(const std::string& profile, const char* name) {
  return (std::filesystem::path(profile).parent_path() / name).string();
}
}  // namespace

std::string default_secure_source_profile() { return beside(default_source_profile(), "secure.xml"); }
std::string default_secure_install_profile() { return beside(default_install_profile(), "secure.xml"); }

std::string resolve_secure_profile_file(const std::string& explicit_path) {
  if (!explicit_path.empty()) return explicit_path;
  std::error_code ec;
  for (const std::string& p : {default_secure_source_profile(), default_secure_install_profile()}) {
    if (std::filesystem::is_regular_file(p, ec)) return p;
  }
  throw std::runtime_error("finhil::dds: DDS-Security requested, but neither " + default_secure_source_profile() +
                           " nor " + default_secure_install_profile() + " exists (and no profile file given)");
}

std::string resolve_profile_file(const std::string& explicit_path) {
  if (!explicit_path.empty()) return explicit_path;
  if (const char* e = env(kEnvProfile); e != nullptr && *e != '\0') return e;
  std::error_code ec;
  for (const std::string& p : {default_source_profile(), default_install_profile()}) {
    if (std::filesystem::is_regular_file(p, ec)) return p;
  }
  throw std::runtime_error("finhil::dds: no DDS profile file: none given, FINHIL_DDS_PROFILE unset, and neither " +
                           default_source_profile() + " nor " + default_install_profile() + " exists");
}

int resolve_domain_id(int explicit_id) {
  int id = explicit_id;
  std::string origin = "domain_id";
  if (id < 0) {
    const char* e = env(kEnvDomain);
    if (e == nullptr || *e == '\0') return kDefaultDomainId;
    origin = std::string(kEnvDomain) + "=" + e;
    char* end = nullptr;
    const long v = std::strtol(e, &end, 10);
    if (end == e || *end != '\0' || v < 0 || v > 232) {
      throw std::runtime_error("finhil::dds: " + origin + " is not a domain id (an integer 0..232)");
    }
    id = static_cast<int>(v);
  }
  if (id > 232) {
    throw std::runtime_error("finhil::dds: " + origin + " = " + std::to_string(id) + " is out of range 0..232");
  }
  return id;
}

std::string resolve_partition(const std::string& explicit_partition) {
  if (!explicit_partition.empty()) return explicit_partition;
  if (const char* e = env(kEnvPartition); e != nullptr && *e != '\0') return e;
  return std::string(kDefaultPartition);
}

std::string read_profile_text(const std::string& path, const std::map<std::string, std::string>& vars) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("finhil::dds: cannot read DDS profile file " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string raw = ss.str();
  std::string out;
  out.reserve(raw.size());
  for (std::size_t i = 0; i < raw.size();) {
    if (raw.compare(i, 2, "${") == 0) {
      const std::size_t close = raw.find('}', i + 2);
      if (close == std::string::npos) {
        throw std::runtime_error("finhil::dds: unterminated ${ in DDS profile file " + path);
      }
      const std::string name = raw.substr(i + 2, close - i - 2);
      if (const auto v = vars.find(name); v != vars.end()) {
        out += v->second;
        i = close + 1;
        continue;
      }
      const char* value = env(name);
      if (value == nullptr || *value == '\0') {
        throw std::runtime_error("finhil::dds: DDS profile file " + path + " needs environment variable " +
                                 name + " (unset or empty" +
                                 (name.rfind("FINHIL_SECURITY_", 0) == 0 ? "; a secure profile: give --security DIR"
                                                                          : "") + ")");
      }
      out += value;
      i = close + 1;
    } else {
      out += raw[i++];
    }
  }
  return out;
}

}  // namespace finhil::dds
