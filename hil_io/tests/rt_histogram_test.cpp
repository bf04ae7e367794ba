// LogLinearHistogram: bucket geometry and percentiles against a sorted reference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "finhil/hil_io/rt/histogram.hpp"

namespace rt = finhil::hil_io::rt;
using H = rt::LogLinearHistogram;

namespace {
// Nearest-rank percentile on sorted data (the definition the histogram documents).
std::int64_t exact_percentile(const std::vector<std::int64_t>& sorted, double q) {
  if (q <= 0.0) return sorted.front();
  if (q >= 1.0) return sorted.back();
  auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}
}  // namespace

TEST(RtHistogram, BucketGeometryIsContiguousAndTight) {
  EXPECT_EQ(H::bucket_index(0), 0U);
  EXPECT_EQ(H::bucket_index(63), 63U);
  EXPECT_EQ(H::bucket_index(64), 64U);
  EXPECT_EQ(H::bucket_index(65), 64U);  // width 2 in the first split octave
  EXPECT_EQ(H::bucket_index(H::kMaxTrackable), H::kBucketCount - 1);
  for (std::size_t i = 0; i + 1 < H::kBucketCount; ++i) {
    ASSERT_EQ(H::bucket_upper(i) + 1, H::bucket_lower(i + 1)) << "gap after bucket " << i;
    ASSERT_EQ(H::bucket_index(H::bucket_lower(i)), i);
    ASSERT_EQ(H::bucket_index(H::bucket_upper(i)), i);
    // Relative width ≤ 1/32 of the lower edge.
    const std::int64_t width = H::bucket_upper(i) - H::bucket_lower(i) + 1;
    ASSERT_LE(width * H::kSubCount, std::max<std::int64_t>(H::bucket_lower(i), 1) + (i < 64 ? 32 : 0));
  }
  EXPECT_EQ(H::bucket_upper(H::kBucketCount - 1), H::kMaxTrackable);
}

TEST(RtHistogram, EmptyAndSingle) {
  H h;
  EXPECT_EQ(h.count(), 0U);
  EXPECT_EQ(h.percentile(0.5), 0);
  h.record(12345);
  EXPECT_EQ(h.count(), 1U);
  EXPECT_EQ(h.min(), 12345);
  EXPECT_EQ(h.max(), 12345);
  EXPECT_EQ(h.percentile(0.5), 12345);  // clamped to [min, max]
  EXPECT_EQ(h.percentile(0.99), 12345);
  EXPECT_DOUBLE_EQ(h.mean(), 12345.0);
}

TEST(RtHistogram, NegativeAndSaturatedValuesAreCounted) {
  H h;
  h.record(-5);
  h.record(H::kMaxTrackable + 1000);
  EXPECT_EQ(h.negatives(), 1U);
  EXPECT_EQ(h.saturated(), 1U);
  EXPECT_EQ(h.min(), 0);
  EXPECT_EQ(h.max(), H::kMaxTrackable + 1000);  // exact max survives saturation
  EXPECT_EQ(h.percentile(1.0), H::kMaxTrackable + 1000);
}

class RtHistogramPercentiles : public ::testing::TestWithParam<int> {};

TEST_P(RtHistogramPercentiles, MatchSortedReferenceWithinBucketError) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(GetParam()) * 7919U + 1U);
  std::vector<std::int64_t> v;
  const int n = 50'000 + GetParam() * 1'000;
  v.reserve(static_cast<std::size_t>(n));
  H h;
  // Lateness-like: lognormal body around ~20 µs plus a heavy tail of rare ms-scale spikes.
  std::lognormal_distribution<double> body(std::log(20'000.0), 0.6);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    double x = body(rng);
    if (u(rng) < 0.002) x *= 100.0;
    if (u(rng) < 0.01) x = std::floor(u(rng) * 64.0);  // some exact small values
    const auto val = static_cast<std::int64_t>(x);
    v.push_back(val);
    h.record(val);
  }
  std::sort(v.begin(), v.end());
  ASSERT_EQ(h.count(), v.size());
  EXPECT_EQ(h.min(), v.front());
  EXPECT_EQ(h.max(), v.back());
  for (double q : {0.0, 0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 0.9999, 1.0}) {
    const std::int64_t exact = exact_percentile(v, q);
    const std::int64_t got = h.percentile(q);
    EXPECT_GE(got, exact) << "q=" << q;
    EXPECT_LE(got, exact + exact / H::kSubCount + 1) << "q=" << q << " exact=" << exact;
  }
  long double sum = 0;
  for (auto x : v) sum += static_cast<long double>(x);
  EXPECT_NEAR(h.mean(), static_cast<double>(sum / static_cast<long double>(v.size())), 1e-6 * h.mean());
}

INSTANTIATE_TEST_SUITE_P(Seeds, RtHistogramPercentiles, ::testing::Values(1, 2, 3, 4));

TEST(RtHistogram, ExactBelow64) {
  H h;
  std::vector<std::int64_t> v;
  for (int i = 0; i < 1000; ++i) {
    const std::int64_t x = (i * 37) % 64;
    v.push_back(x);
    h.record(x);
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.1, 0.33, 0.5, 0.77, 0.99}) EXPECT_EQ(h.percentile(q), exact_percentile(v, q)) << q;
}

TEST(RtHistogram, MergeEqualsRecordingEverything) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<std::int64_t> d(0, 5'000'000);
  H a, b, all;
  for (int i = 0; i < 10'000; ++i) {
    const auto x = d(rng);
    ((i % 3) ? a : b).record(x);
    all.record(x);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), all.count());
  EXPECT_EQ(a.min(), all.min());
  EXPECT_EQ(a.max(), all.max());
  for (std::size_t i = 0; i < H::kBucketCount; ++i) ASSERT_EQ(a.bucket_count_at(i), all.bucket_count_at(i));
  EXPECT_EQ(a.percentile(0.99), all.percentile(0.99));
  a.reset();
  EXPECT_EQ(a.count(), 0U);
  EXPECT_EQ(a.max(), 0);
}

TEST(RtHistogram, CountAboveAndSummary) {
  H h;
  for (int i = 1; i <= 100; ++i) h.record(i * 1000);  // 1 µs … 100 µs
  EXPECT_EQ(h.count_above(100'000), 0U);
  EXPECT_EQ(h.count_above(0), 100U);
  // 90 000 sits in a bucket [88 064, 90 111]: samples 91 000 … 100 000 lie in later buckets.
  EXPECT_EQ(h.count_above(90'000), 10U);
  const rt::HistogramSummary s = rt::summarize(h);
  EXPECT_EQ(s.count, 100U);
  EXPECT_EQ(s.min_ns, 1000);
  EXPECT_EQ(s.max_ns, 100'000);
  EXPECT_GE(s.p50_ns, 50'000);
  EXPECT_LE(s.p50_ns, 50'000 + 50'000 / 32);
  EXPECT_GE(s.p99_ns, 99'000);
  EXPECT_LE(s.p99_ns, 100'000);
}
