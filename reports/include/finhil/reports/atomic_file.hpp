#pragma once
// Atomic file writes: the content goes to a temporary file in the destination's directory, is flushed and
// fsync'ed, then renamed over the destination. On any failure (including an exception thrown by the writer)
// the temporary is removed and the destination is left as it was: never a truncated file that looks complete.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace finhil::reports {

void write_file_atomic(const std::filesystem::path& dest, std::string_view content);
void write_file_atomic(const std::filesystem::path& dest, const std::function<void(std::ostream&)>& writer);

}  // namespace finhil::reports
