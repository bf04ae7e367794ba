#include "finhil/reports/atomic_file.hpp"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <streambuf>
#include <system_error>

namespace finhil::reports {

namespace fs = std::filesystem;

namespace {

// An output stream buffer on a file descriptor (64 KiB buffer); failure() once a write failed.
class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd) { setp(buf_, buf_ + sizeof buf_); }
  ~FdBuf() override = default;
  [[nodiscard]] int error() const noexcept { return errno_; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    const char* p = pbase();
    while (p < pptr()) {
      const ssize_t n = ::write(fd_, p, static_cast<std::size_t>(pptr() - p));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        errno_ = n < 0 ? errno : EIO;
        return false;
      }
      p += n;
    }
    setp(buf_, buf_ + sizeof buf_);
    return true;
  }
  int fd_;
  int errno_ = 0;
  char buf_[1 << 16];
};

// The process's umask, read without changing it (Linux ≥ 4.7 reports it in /proc/self/status).
mode_t current_umask() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("Umask:", 0) == 0) return static_cast<mode_t>(std::stoul(line.substr(6), nullptr, 8));
  return 022;
}

// Creates `.NAME.tmp.XXXXXXXXXXXX` next to the destination: a random name, O_CREAT|O_EXCL|O_NOFOLLOW, so a file
// or symlink planted under a predictable name is never opened or followed.
int create_temp(const fs::path& dir, const fs::path& dest, fs::path& tmp) {
  static constexpr char kAlphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  for (int attempt = 0; attempt < 100; ++attempt) {
    unsigned char rnd[12];
    if (::getrandom(rnd, sizeof rnd, 0) != static_cast<ssize_t>(sizeof rnd))
      throw std::runtime_error(dir.string() + ": getrandom failed: " + std::strerror(errno));
    std::string suffix;
    for (unsigned char b : rnd) suffix += kAlphabet[b % (sizeof kAlphabet - 1)];
    tmp = dir / ("." + dest.filename().string() + ".tmp." + suffix);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd >= 0) return fd;
    if (errno != EEXIST) throw std::runtime_error(tmp.string() + ": cannot create: " + std::strerror(errno));
  }
  throw std::runtime_error(dir.string() + ": cannot create a unique temporary file");
}

void fsync_dir(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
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
  fs::path tmp;
  int fd = create_temp(dir, dest, tmp);
  try {
    // mkstemp-style files are 0600; a record gets the umask's mode (0644 by default, 0600 under --private).
    if (::fchmod(fd, 0666 & ~current_umask()) != 0)
      throw std::runtime_error(tmp.string() + ": chmod: " + std::strerror(errno));
    FdBuf buf(fd);
    std::ostream out(&buf);
    writer(out);
    out.flush();
    if (!out || buf.error() != 0)
      throw std::runtime_error(tmp.string() + ": write failed: " + std::strerror(buf.error() ? buf.error() : EIO));
    if (::fsync(fd) != 0) throw std::runtime_error(tmp.string() + ": fsync: " + std::strerror(errno));
    const int closed = ::close(fd);
    fd = -1;
    if (closed != 0) throw std::runtime_error(tmp.string() + ": close: " + std::strerror(errno));
  } catch (...) {
    if (fd >= 0) ::close(fd);
    std::error_code rm;
    fs::remove(tmp, rm);
    throw;
  }
  // rename() replaces a symlink at `dest` itself, never its target.
  if (::rename(tmp.c_str(), dest.c_str()) != 0) {
    const int e = errno;
    fs::remove(tmp, ec);
    throw std::runtime_error(dest.string() + ": cannot rename into place: " + std::strerror(e));
  }
  fsync_dir(dir);
}

void write_file_atomic(const fs::path& dest, std::string_view content) {
  write_file_atomic(dest, [&](std::ostream& o) { o.write(content.data(), static_cast<std::streamsize>(content.size())); });
}

}  // namespace finhil::reports
