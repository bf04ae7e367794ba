#pragma once
// Allocation counter for the real-time tests: the test binary replaces the global operator new/delete.
#include <cstddef>

namespace finhil::test {
/// Number of operator new calls so far (all threads).
std::size_t allocation_count() noexcept;
}  // namespace finhil::test
