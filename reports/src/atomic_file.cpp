#include "finhil/reports/atomic_file.hpp"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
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

// An output stream buffer over an AtomicFile (the writer of write_file_atomic's stream form).
class FileBuf : public std::streambuf {
 public:
  explicit FileBuf(AtomicFile& f) : f_(f) {}

 protected:
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    const char ch = traits_type::to_char_type(c);
    return f_.write(std::string_view(&ch, 1)) ? c : traits_type::eof();
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    return f_.write(std::string_view(s, static_cast<std::size_t>(n))) ? n : 0;
  }

 private:
  AtomicFile& f_;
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
    if (errno != EEXIST) throw WriteError(dest, errno, 0, "cannot create the temporary " + tmp.string());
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

std::string errno_text(int error) {
  const char* name = ::strerrordesc_np(error) != nullptr ? ::strerrorname_np(error) : nullptr;
  return std::string(std::strerror(error)) + (name != nullptr ? " (" + std::string(name) + ")" : "");
}

WriteError::WriteError(fs::path path, int error, std::uint64_t bytes, const std::string& what_failed)
    : std::runtime_error(path.string() + ": " + what_failed + " after " + std::to_string(bytes) +
                         " bytes: " + errno_text(error)),
      path_(std::move(path)), error_(error), bytes_(bytes) {}

AtomicFile::AtomicFile(fs::path dest) : dest_(std::move(dest)) {
  const fs::path dir = dest_.parent_path().empty() ? fs::path(".") : dest_.parent_path();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw WriteError(dest_, ec.value(), 0, "cannot create directory " + dir.string());
  fd_ = create_temp(dir, dest_, tmp_);
  // mkstemp-style files are 0600; a record gets the umask's mode (0644 by default, 0600 under --private).
  if (::fchmod(fd_, 0666 & ~current_umask()) != 0) fail(errno, "chmod of " + tmp_.string());
}

AtomicFile::~AtomicFile() { discard(); }

bool AtomicFile::drain() noexcept {
  std::size_t at = 0;
  while (at < used_) {
    const ssize_t n = ::write(fd_, buf_ + at, used_ - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      errno_ = n < 0 ? errno : EIO;
      used_ = 0;  // what was not written is lost: bytes() stays the count that reached the disk
      return false;
    }
    at += static_cast<std::size_t>(n);
    written_ += static_cast<std::uint64_t>(n);
  }
  used_ = 0;
  return true;
}

bool AtomicFile::write(std::string_view data) noexcept {
  if (errno_ != 0 || fd_ < 0) return false;
  while (!data.empty()) {
    if (used_ == sizeof buf_ && !drain()) return false;
    const std::size_t n = std::min(data.size(), sizeof buf_ - used_);
    std::memcpy(buf_ + used_, data.data(), n);
    used_ += n;
    data.remove_prefix(n);
  }
  return true;
}

void AtomicFile::fail(int error, const std::string& what_failed) {
  const std::uint64_t bytes = written_;
  discard();
  throw WriteError(dest_, error, bytes, what_failed);
}

void AtomicFile::flush() {
  if (fd_ < 0) throw WriteError(dest_, errno_ != 0 ? errno_ : EBADF, written_, "write (already closed)");
  if (errno_ == 0) (void)drain();
  if (errno_ != 0) fail(errno_, "write failed");
}

void AtomicFile::commit(const fs::path& as) {
  dest_ = as;
  commit();
}

void AtomicFile::commit() {
  flush();
  if (::fsync(fd_) != 0) fail(errno, "fsync failed");
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) fail(errno, "close failed");
  // rename() replaces a symlink at `dest` itself, never its target.
  if (::rename(tmp_.c_str(), dest_.c_str()) != 0) fail(errno, "cannot rename into place");
  tmp_.clear();
  fsync_dir(dest_.parent_path().empty() ? fs::path(".") : dest_.parent_path());
}

void AtomicFile::discard() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  used_ = 0;
  if (!tmp_.empty()) {
    std::error_code ec;
    fs::remove(tmp_, ec);
    tmp_.clear();
  }
}

void write_file_atomic(const fs::path& dest, const std::function<void(std::ostream&)>& writer) {
  AtomicFile f(dest);
  FileBuf buf(f);
  std::ostream out(&buf);
  writer(out);  // an exception here: ~AtomicFile removes the temporary
  out.flush();
  f.commit();
}

void write_file_atomic(const fs::path& dest, std::string_view content) {
  AtomicFile f(dest);
  (void)f.write(content);
  f.commit();
}

}  // namespace finhil::reports
