#pragma once
// Test-only allocation counter: this test binary replaces the global operator new/delete (rt_alloc_guard.cpp);
// while an AllocGuard is alive, every allocation made BY THE SAME THREAD is counted.
#include <cstdint>

namespace finhil::hil_io::rt::test {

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

}  // namespace finhil::hil_io::rt::test
