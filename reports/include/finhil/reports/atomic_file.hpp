#pragma once
// Atomic file writes: the content goes to a temporary file in the destination's directory, is flushed and
// fsync'ed, then renamed over the destination. On any failure (including an exception thrown by the writer)
// the temporary is removed and the destination is left as it was: never a truncated file that looks complete.
// The temporary has a random name (`.NAME.tmp.RANDOM`) and is created with O_CREAT|O_EXCL|O_NOFOLLOW|O_CLOEXEC
// (a planted file or symlink is never opened); rename() replaces a symlink at the destination, never its
// target. The file gets the mode 0666 & ~umask (0644 by default; `bench run --private` sets the umask 077: 0600).
// A failed write (a full disk: ENOSPC) is reported as a WriteError naming the destination, the cause and the
// bytes written before it.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace finhil::reports {

/// A record could not be written: `path` (the destination), `error` (errno), `bytes` written before the failure.
class WriteError : public std::runtime_error {
 public:
  WriteError(std::filesystem::path path, int error, std::uint64_t bytes, const std::string& what_failed);
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
  [[nodiscard]] int error() const noexcept { return error_; }
  [[nodiscard]] std::uint64_t bytes() const noexcept { return bytes_; }

 private:
  std::filesystem::path path_;
  int error_;
  std::uint64_t bytes_;
};

/// A file streamed under its temporary name and renamed into place by commit() (for records written while a
/// run goes on, such as can.log). write() buffers 64 KiB; the first failed write is kept and every later write
/// is refused; commit() throws it. An object destroyed (or discard()ed) before commit() removes its temporary.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path dest);  ///< creates the temporary; throws WriteError
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends `data`; false once any write failed (nothing more is written).
  bool write(std::string_view data) noexcept;
  /// Writes the buffer to the temporary (to read it back before commit); throws WriteError (the temporary is
  /// removed) when this or an earlier write failed.
  void flush();
  /// Flushes, fsyncs, closes and renames over the destination (or over `as`); throws WriteError naming the
  /// destination (the temporary is removed).
  void commit();
  void commit(const std::filesystem::path& as);
  /// Removes the temporary (idempotent; nothing after commit()).
  void discard() noexcept;
  [[nodiscard]] std::uint64_t bytes() const noexcept { return written_ + used_; }  ///< bytes accepted so far
  [[nodiscard]] int error() const noexcept { return errno_; }                      ///< the first failure, 0 if none
  [[nodiscard]] const std::filesystem::path& dest() const noexcept { return dest_; }
  [[nodiscard]] const std::filesystem::path& temp_path() const noexcept { return tmp_; }

 private:
  bool drain() noexcept;
  [[noreturn]] void fail(int error, const std::string& what_failed);
  std::filesystem::path dest_, tmp_;
  int fd_ = -1;
  int errno_ = 0;
  std::uint64_t written_ = 0;  ///< bytes on disk (written by write(2))
  std::size_t used_ = 0;       ///< bytes in buf_
  char buf_[1 << 16];
};

void write_file_atomic(const std::filesystem::path& dest, std::string_view content);
void write_file_atomic(const std::filesystem::path& dest, const std::function<void(std::ostream&)>& writer);

/// "strerror (ENAME)", e.g. "No space left on device (ENOSPC)".
[[nodiscard]] std::string errno_text(int error);

}  // namespace finhil::reports
