#pragma once
// finhil::hil_io::rt — fixed-size log-linear histogram of non-negative int64 values (nanoseconds).
//
// Layout (HdrHistogram-like, 5 significant bits): values 0..63 each have their own bucket (exact); above,
// every power-of-two range [2^e, 2^(e+1)) is split into 32 equal sub-buckets, so a bucket is at most 1/32
// (3.1 %) of its lower edge wide. Values up to kMaxTrackable (2^44 ns ≈ 4.9 h) are bucketed; larger values
// land in the last bucket (counted in saturated()). min/max/sum are exact.
//
// record() is O(1), branch-light, never allocates (the bucket array is inside the object: ~10 KiB) —
// usable inside a real-time cycle. Not thread-safe: one writer; read after the writer stopped or from the
// writer's own thread (copy it out through an SpscRing/summary for other threads).
//
// Percentile definition (nearest rank): percentile(q) is the value of the sample with rank
// r = max(1, ceil(q·N)) in ascending order. The histogram returns the upper edge of the bucket that holds
// that sample, clamped to [min(), max()]; hence exact ≤ percentile(q) ≤ exact·(1 + 1/32) and exact
// below 64. percentile(1.0) == max(), percentile(0.0) == min().
#include <array>
#include <cstddef>
#include <cstdint>

namespace finhil::hil_io::rt {

class LogLinearHistogram {
 public:
  static constexpr int kSubBits = 5;                               ///< 32 sub-buckets per octave
  static constexpr std::int64_t kSubCount = 1 << kSubBits;         ///< 32
  static constexpr int kMaxExponent = 43;                          ///< highest octave 2^43..2^44-1
  static constexpr std::int64_t kMaxTrackable = (std::int64_t{1} << (kMaxExponent + 1)) - 1;
  static constexpr std::size_t kBucketCount =
      static_cast<std::size_t>((kMaxExponent - kSubBits) * kSubCount + 2 * kSubCount);  ///< 1280

  LogLinearHistogram() noexcept = default;

  /// Add one sample. Negative values are recorded as 0 and counted in negatives().        // real-time
  void record(std::int64_t value) noexcept;
  /// Add `n` samples of the same value.                                                   // real-time
  void record_n(std::int64_t value, std::uint64_t n) noexcept;
  /// Add all samples of another histogram.                                                // real-time
  void merge(const LogLinearHistogram& other) noexcept;
  void reset() noexcept;                                                                   // real-time

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t min() const noexcept { return count_ ? min_ : 0; }
  [[nodiscard]] std::int64_t max() const noexcept { return count_ ? max_ : 0; }
  [[nodiscard]] double mean() const noexcept;
  /// Samples that were < 0 (recorded as 0) / > kMaxTrackable (recorded in the last bucket).
  [[nodiscard]] std::uint64_t negatives() const noexcept { return negatives_; }
  [[nodiscard]] std::uint64_t saturated() const noexcept { return saturated_; }
  /// Nearest-rank percentile, q in [0, 1] (clamped); 0 when empty. See the header comment. O(buckets).
  [[nodiscard]] std::int64_t percentile(double q) const noexcept;
  /// Number of samples strictly greater than `value` (bucket resolution: counts whole buckets whose lower
  /// edge is > value; exact below 64).
  [[nodiscard]] std::uint64_t count_above(std::int64_t value) const noexcept;

  // Bucket geometry (public for tests and exporters).
  [[nodiscard]] static std::size_t bucket_index(std::int64_t value) noexcept;
  [[nodiscard]] static std::int64_t bucket_lower(std::size_t index) noexcept;
  [[nodiscard]] static std::int64_t bucket_upper(std::size_t index) noexcept;  ///< inclusive
  [[nodiscard]] std::uint64_t bucket_count_at(std::size_t index) const noexcept { return buckets_[index]; }

 private:
  std::array<std::uint64_t, kBucketCount> buckets_{};
  std::uint64_t count_ = 0;
  std::uint64_t negatives_ = 0;
  std::uint64_t saturated_ = 0;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
  long double sum_ = 0.0L;
};

/// Small, trivially copyable digest of a histogram (what status messages and JSON carry).
struct HistogramSummary {
  std::uint64_t count = 0;
  std::int64_t min_ns = 0;
  std::int64_t p50_ns = 0;
  std::int64_t p90_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t p999_ns = 0;
  std::int64_t max_ns = 0;
  double mean_ns = 0.0;
};
[[nodiscard]] HistogramSummary summarize(const LogLinearHistogram& h) noexcept;

}  // namespace finhil::hil_io::rt
