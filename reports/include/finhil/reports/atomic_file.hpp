#pragma once
// Atomic file writes: the content goes to a temporary file in the destination's directory, is flushed and
// fsync'ed, then renamed over the destination. On any failure (including an exception thrown by the writer)
// the temporary is removed and the destination is left as it was: never a truncated file that looks complete.
// The temporary has a random name and is created with O_CREAT|O_EXCL|O_NOFOLLOW|O_CLOEXEC (a planted file or
// symlink is never opened); rename() replaces a symlink at the destination, never its target. The file gets
// the mode 0666 & ~umask (0644 by default; `bench run --private` sets the umask 077: 0600).
#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace finhil::reports {

void write_file_atomic(const std::filesystem::path& dest, std::string_view content);
void write_file_atomic(const std::filesystem::path& dest, const std::function<void(std::ostream&)>& writer);

}  // namespace finhil::reports
