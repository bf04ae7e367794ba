// finhil::hil_io::rt — log-linear histogram.
#include <algorithm>
#include <bit>
#include <cmath>

#include "finhil/hil_io/rt/histogram.hpp"

namespace finhil::hil_io::rt {

std::size_t LogLinearHistogram::bucket_index(std::int64_t value) noexcept {
  if (value < 0) value = 0;
  if (value > kMaxTrackable) value = kMaxTrackable;
  const auto v = static_cast<std::uint64_t>(value);
  if (v < static_cast<std::uint64_t>(2 * kSubCount)) return static_cast<std::size_t>(v);
  const int e = 63 - std::countl_zero(v);  // floor(log2 v) >= kSubBits + 1
  const int shift = e - kSubBits;          // >= 1
  const std::uint64_t sub = v >> shift;    // in [kSubCount, 2 kSubCount)
  return static_cast<std::size_t>(static_cast<std::uint64_t>(shift) * static_cast<std::uint64_t>(kSubCount) +
                                  sub);
}

std::int64_t LogLinearHistogram::bucket_lower(std::size_t index) noexcept {
  const auto i = static_cast<std::int64_t>(index);
  if (i < 2 * kSubCount) return i;
  const std::int64_t shift = i / kSubCount - 1;
  const std::int64_t sub = i - shift * kSubCount;  // in [kSubCount, 2 kSubCount)
  return sub << shift;
}

std::int64_t LogLinearHistogram::bucket_upper(std::size_t index) noexcept {
  const auto i = static_cast<std::int64_t>(index);
  if (i < 2 * kSubCount) return i;
  const std::int64_t shift = i / kSubCount - 1;
  return bucket_lower(index) + (std::int64_t{1} << shift) - 1;
}

void LogLinearHistogram::record(std::int64_t value) noexcept { record_n(value, 1); }

void LogLinearHistogram::record_n(std::int64_t value, std::uint64_t n) noexcept {
  if (n == 0) return;
  if (value < 0) {
    negatives_ += n;
    value = 0;
  } else if (value > kMaxTrackable) {
    saturated_ += n;
  }
  buckets_[bucket_index(value)] += n;
  if (count_ == 0) {
    min_ = max_ = value;
  } else {
    min_ = std::min(min_, value);
    max_ = std::max(max_, value);
  }
  count_ += n;
  sum_ += static_cast<long double>(value) * static_cast<long double>(n);
}

void LogLinearHistogram::merge(const LogLinearHistogram& other) noexcept {
  if (other.count_ == 0) return;
  for (std::size_t i = 0; i < kBucketCount; ++i) buckets_[i] += other.buckets_[i];
  if (count_ == 0) {
    min_ = other.min_;
    max_ = other.max_;
  } else {
    min_ = std::min(min_, other.min_);
    max_ = std::max(max_, other.max_);
  }
  count_ += other.count_;
  negatives_ += other.negatives_;
  saturated_ += other.saturated_;
  sum_ += other.sum_;
}

void LogLinearHistogram::reset() noexcept { *this = LogLinearHistogram{}; }

double LogLinearHistogram::mean() const noexcept {
  return count_ ? static_cast<double>(sum_ / static_cast<long double>(count_)) : 0.0;
}

std::int64_t LogLinearHistogram::percentile(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) return min_;  // also catches NaN
  if (q >= 1.0) return max_;
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  rank = std::clamp<std::uint64_t>(rank, 1, count_);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < kBucketCount; ++i) {
    seen += buckets_[i];
    if (seen >= rank) return std::clamp(bucket_upper(i), min_, max_);
  }
  return max_;
}

std::uint64_t LogLinearHistogram::count_above(std::int64_t value) const noexcept {
  if (count_ == 0 || value >= max_) return 0;
  if (value < min_) return count_;
  std::uint64_t n = 0;
  for (std::size_t i = bucket_index(value) + 1; i < kBucketCount; ++i) n += buckets_[i];
  return n;
}

HistogramSummary summarize(const LogLinearHistogram& h) noexcept {
  HistogramSummary s;
  s.count = h.count();
  s.min_ns = h.min();
  s.p50_ns = h.percentile(0.50);
  s.p90_ns = h.percentile(0.90);
  s.p99_ns = h.percentile(0.99);
  s.p999_ns = h.percentile(0.999);
  s.max_ns = h.max();
  s.mean_ns = h.mean();
  return s;
}

}  // namespace finhil::hil_io::rt
