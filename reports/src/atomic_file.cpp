#include "finhil/reports/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace finhil::reports {

namespace fs = std::filesystem;

namespace {

fs::path temp_name(const fs::path& dest) {
  static std::atomic<unsigned> counter{0};
  std::ostringstream o;
  o << "." << dest.filename().string() << ".tmp." << ::getpid() << "." << counter++;
  return dest.parent_path() / o.str();
}

void fsync_path(const fs::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

void write_file_atomic(const fs::path& dest, const std::function<void(std::ostream&)>& writer) {
  const fs::path dir = dest.parent_path().empty() ? fs::path(".") : dest.parent_path();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir.string() + ": cannot create directory: " + ec.message());
  const fs::path tmp = temp_name(dir / dest.filename());
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw std::runtime_error(tmp.string() + ": cannot create: " + std::strerror(errno));
      writer(out);
      out.flush();
      if (!out) throw std::runtime_error(tmp.string() + ": write failed");
    }
    fsync_path(tmp, O_RDONLY);
    fs::rename(tmp, dest);  // atomic on POSIX within one file system
    fsync_path(dir, O_RDONLY | O_DIRECTORY);
  } catch (...) {
    std::error_code rm;
    fs::remove(tmp, rm);
    throw;
  }
}

void write_file_atomic(const fs::path& dest, std::string_view content) {
  write_file_atomic(dest, [&](std::ostream& o) { o.write(content.data(), static_cast<std::streamsize>(content.size())); });
}

}  // namespace finhil::reports
