#include "core/loop_stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "core/alloc_counter.hpp"

namespace forklift::core {
namespace {

TEST(RunningStats, EmptyIsAllZero) {
  RunningStats s;
  EXPECT_EQ(s.count(), 0u);
  EXPECT_EQ(s.min(), 0.0);
  EXPECT_EQ(s.max(), 0.0);
  EXPECT_EQ(s.mean(), 0.0);
  EXPECT_EQ(s.stddev(), 0.0);
}

TEST(RunningStats, MatchesHandComputedValues) {
  // 2 4 4 4 5 5 7 9: sum 40, mean 5, squared deviations 9+1+1+1+0+0+4+16 = 32,
  // sample variance 32 / 7.
  RunningStats s;
  for (double x : {2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0}) s.add(x);
  EXPECT_EQ(s.count(), 8u);
  EXPECT_DOUBLE_EQ(s.min(), 2.0);
  EXPECT_DOUBLE_EQ(s.max(), 9.0);
  EXPECT_DOUBLE_EQ(s.mean(), 5.0);
  EXPECT_DOUBLE_EQ(s.variance(), 32.0 / 7.0);
  EXPECT_DOUBLE_EQ(s.stddev(), std::sqrt(32.0 / 7.0));
}

TEST(RunningStats, SingleValueHasNoSpread) {
  RunningStats s;
  s.add(-3.5);
  EXPECT_EQ(s.min(), -3.5);
  EXPECT_EQ(s.max(), -3.5);
  EXPECT_EQ(s.mean(), -3.5);
  EXPECT_EQ(s.stddev(), 0.0);
}

TEST(RunningStats, StableWithLargeOffset) {
  // The naive sum-of-squares formula loses every digit here; Welford keeps them.
  RunningStats s;
  for (double x : {1e9 + 4, 1e9 + 7, 1e9 + 13, 1e9 + 16}) s.add(x);
  EXPECT_DOUBLE_EQ(s.mean(), 1e9 + 10);
  EXPECT_DOUBLE_EQ(s.variance(), 30.0);  // (36 + 9 + 9 + 36) / 3
}

TEST(LatencyHistogram, BoundsAre125PerDecadeFrom1usTo1s) {
  const auto& b = LatencyHistogram::kUpperBoundsUs;
  EXPECT_EQ(b.front(), 1.0);
  EXPECT_EQ(b.back(), 1e6);
  for (std::size_t i = 0; i + 3 < b.size(); ++i) EXPECT_DOUBLE_EQ(b[i + 3], 10.0 * b[i]) << i;
  EXPECT_EQ(LatencyHistogram::kBucketCount, 20u);
  EXPECT_TRUE(std::isinf(LatencyHistogram::upper_bound_us(19)));
  EXPECT_EQ(LatencyHistogram::upper_bound_us(2), 5.0);
  EXPECT_EQ(LatencyHistogram::lower_bound_us(0), 0.0);
  EXPECT_EQ(LatencyHistogram::lower_bound_us(3), 5.0);
  EXPECT_EQ(LatencyHistogram::lower_bound_us(19), 1e6);
}

TEST(LatencyHistogram, BucketEdgesAreInclusiveAbove) {
  EXPECT_EQ(LatencyHistogram::bucket_of(-3.0), 0u);
  EXPECT_EQ(LatencyHistogram::bucket_of(0.5), 0u);
  EXPECT_EQ(LatencyHistogram::bucket_of(1.0), 0u);
  EXPECT_EQ(LatencyHistogram::bucket_of(1.5), 1u);
  EXPECT_EQ(LatencyHistogram::bucket_of(2.0), 1u);
  EXPECT_EQ(LatencyHistogram::bucket_of(3.0), 2u);
  EXPECT_EQ(LatencyHistogram::bucket_of(1e6), 18u);
  EXPECT_EQ(LatencyHistogram::bucket_of(1e6 + 1), 19u);
  EXPECT_EQ(LatencyHistogram::bucket_of(std::numeric_limits<double>::quiet_NaN()), 19u);
}

TEST(LatencyHistogram, EmptyPercentileIsZero) {
  LatencyHistogram h;
  EXPECT_EQ(h.percentile(50), 0.0);
  EXPECT_EQ(h.count(), 0u);
}

TEST(LatencyHistogram, PercentileInterpolatesInsideOneBucket) {
  LatencyHistogram h;
  for (int us = 11; us <= 20; ++us) h.add(us);  // all ten in (10, 20]
  EXPECT_EQ(h.buckets()[4], 10u);
  EXPECT_DOUBLE_EQ(h.percentile(50), 15.0);  // 10 + 10 * 5/10
  EXPECT_DOUBLE_EQ(h.percentile(99), 19.9);  // 10 + 10 * 9.9/10
  EXPECT_DOUBLE_EQ(h.percentile(0), 11.0);   // lower edge 10, clamped to observed min
  EXPECT_DOUBLE_EQ(h.percentile(100), 20.0);
}

TEST(LatencyHistogram, PercentileAcrossBucketsClampedToMax) {
  LatencyHistogram h;
  for (int i = 0; i < 90; ++i) h.add(3.0);    // (2, 5]
  for (int i = 0; i < 10; ++i) h.add(150.0);  // (100, 200]
  EXPECT_EQ(h.count(), 100u);
  EXPECT_NEAR(h.percentile(50), 2.0 + 3.0 * 50.0 / 90.0, 1e-12);
  EXPECT_DOUBLE_EQ(h.percentile(90), 5.0);
  EXPECT_DOUBLE_EQ(h.percentile(91), 110.0);  // 100 + 100 * 1/10
  EXPECT_DOUBLE_EQ(h.percentile(95), 150.0);  // 100 + 100 * 5/10
  EXPECT_DOUBLE_EQ(h.percentile(99), 150.0);  // 190 clamped to the observed max
  EXPECT_DOUBLE_EQ(h.max(), 150.0);
  EXPECT_DOUBLE_EQ(h.min(), 3.0);
}

TEST(LatencyHistogram, OverflowBucketUsesObservedMax) {
  LatencyHistogram h;
  h.add(2e6);
  h.add(3e6);
  EXPECT_EQ(h.buckets()[19], 2u);
  EXPECT_DOUBLE_EQ(h.percentile(50), 2e6);  // 1e6 + (3e6 - 1e6) * 1/2
  EXPECT_DOUBLE_EQ(h.percentile(100), 3e6);
}

TEST(LatencyStats, SummaryCombinesWelfordAndHistogram) {
  LatencyStats s;
  for (int us = 11; us <= 20; ++us) s.add(us);
  const StatSummary sum = s.summary();
  EXPECT_EQ(sum.count, 10u);
  EXPECT_DOUBLE_EQ(sum.min, 11.0);
  EXPECT_DOUBLE_EQ(sum.max, 20.0);
  EXPECT_DOUBLE_EQ(sum.mean, 15.5);
  EXPECT_NEAR(sum.stddev, std::sqrt(82.5 / 9.0), 1e-12);  // sum of squared deviations 82.5
  EXPECT_DOUBLE_EQ(sum.p50, 15.0);
  EXPECT_DOUBLE_EQ(sum.p99, 19.9);
  const auto& b = s.histogram().buckets();
  EXPECT_EQ(std::accumulate(b.begin(), b.end(), std::uint64_t{0}), 10u);
}

TEST(LatencyStats, AddAndSummaryDoNotAllocate) {
  LatencyStats s;
  const std::uint64_t before = alloc_counter::thread_count();
  {
    alloc_counter::ScopedCounting counting;
    for (int i = 0; i < 1000; ++i) s.add(i * 1.7);
    const StatSummary sum = s.summary();
    EXPECT_EQ(sum.count, 1000u);
  }
  EXPECT_EQ(alloc_counter::thread_count(), before);
}

}  // namespace
}  // namespace forklift::core
