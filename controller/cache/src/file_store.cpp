// The file-backed certificate store (file_store.hpp).
#include "finhil/certificate_cache/file_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

namespace finhil::reports::detail {
const char* git_revision() noexcept;  // generated at build time (reports/build_info.cmake)
const char* finhil_version() noexcept;
}  // namespace finhil::reports::detail

namespace finhil::certificate_cache {

namespace {

constexpr const char* kSchema = "finhil-certificate-cache/1";
constexpr off_t kMaxEntryBytes = 4 << 20;

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::string(v) : std::string();
}

std::string fnv64_hex(const std::string& s) {
  std::uint64_t h = 14695981039346656037ull;
  for (const unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  std::ostringstream os;
  os << std::hex << std::setw(16) << std::setfill('0') << h;
  return os.str();
}

bool write_all(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::write(fd, s.data() + off, s.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += static_cast<std::size_t>(n);
  }
  return true;
}

std::optional<std::string> read_regular(const std::filesystem::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return std::nullopt;
  struct stat st {};
  std::optional<std::string> out;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size <= kMaxEntryBytes) {
    std::string s(static_cast<std::size_t>(st.st_size), '\0');
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::read(fd, s.data() + off, s.size() - off);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      off += static_cast<std::size_t>(n);
    }
    if (off == s.size()) out = std::move(s);
  }
  ::close(fd);
  return out;
}

}  // namespace

std::optional<std::filesystem::path> default_dir() {
  if (const std::string d = env("FINHIL_CACHE_DIR"); !d.empty()) return std::filesystem::path(d);
  if (const std::string x = env("XDG_CACHE_HOME"); !x.empty()) return std::filesystem::path(x) / "finhil";
  if (const std::string h = env("HOME"); !h.empty()) return std::filesystem::path(h) / ".cache" / "finhil";
  return std::nullopt;
}

bool disabled_by_env() {
  const std::string v = env("FINHIL_NO_CACHE");
  return !v.empty() && v != "0";
}

std::string build_identity() {
  std::string id = std::string("finhil ") + reports::detail::finhil_version() + " " + reports::detail::git_revision();
  const std::string rev = reports::detail::git_revision();
  if (rev == "unknown" || rev.find("-dirty") != std::string::npos) {
    struct stat st {};
    if (::stat("/proc/self/exe", &st) == 0)
      id += " exe " + std::to_string(st.st_size) + " " + std::to_string(st.st_mtim.tv_sec) + "." +
            std::to_string(st.st_mtim.tv_nsec);
  }
  return id;
}

FileCertificateStore::FileCertificateStore(std::filesystem::path dir, std::string build)
    : dir_(std::move(dir)), build_(std::move(build)) {}

std::filesystem::path FileCertificateStore::file_for(const std::string& key) const {
  return dir_ / ("cert-" + fnv64_hex(build_ + "\n" + key) + ".json");
}

std::optional<std::string> FileCertificateStore::load(const std::string& key) {
  const auto text = read_regular(file_for(key));
  if (!text) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(*text);
    if (j.at("schema") != kSchema || j.at("build") != build_ || j.at("key") != key) return std::nullopt;
    return j.at("text").get<std::string>();
  } catch (const std::exception&) {
    return std::nullopt;  // corrupt or foreign: the caller recomputes
  }
}

void FileCertificateStore::save(const std::string& key, const std::string& text) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) return;
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path final_path = file_for(key);
  const std::filesystem::path tmp =
      dir_ / (".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)) + "-" +
              final_path.filename().string());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) return;
  const std::string body =
      nlohmann::json{{"schema", kSchema}, {"build", build_}, {"key", key}, {"text", text}}.dump();
  const bool ok = write_all(fd, body) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), final_path.c_str()) != 0) ::unlink(tmp.c_str());
}

std::unique_ptr<FileCertificateStore> open_default(bool no_cache) {
  if (no_cache || disabled_by_env()) return nullptr;
  const auto dir = default_dir();
  if (!dir) return nullptr;
  return std::make_unique<FileCertificateStore>(*dir, build_identity());
}

}  // namespace finhil::certificate_cache
