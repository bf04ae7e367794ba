#pragma once
// Test-only allocation counter (Drake's LimitMalloc idea), the one every real-time test uses: a test binary that
// links finhil::test_alloc (tests/support/alloc_guard.cpp) replaces the global operator new/delete; while an
// AllocGuard is alive, every allocation made BY THE SAME THREAD is counted.
//
//   finhil::test::AllocGuard g;
//   controller.update(m, r);            // the real-time call
//   EXPECT_EQ(g.count(), 0u);
#include <cstdint>

namespace finhil::test {

std::uint64_t thread_allocations() noexcept;  ///< allocations by this thread while a guard was active

class AllocGuard {
 public:
  AllocGuard() noexcept;
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  /// Allocations by this thread since the guard was created.
  [[nodiscard]] std::uint64_t count() const noexcept;

 private:
  std::uint64_t start_;
};

}  // namespace finhil::test
