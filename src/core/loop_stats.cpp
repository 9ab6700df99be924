#include "core/loop_stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace forklift::core {

void RunningStats::add(double x) noexcept {
  ++count_;
  if (count_ == 1) {
    min_ = x;
    max_ = x;
  } else {
    min_ = std::min(min_, x);
    max_ = std::max(max_, x);
  }
  const double delta = x - mean_;
  mean_ += delta / static_cast<double>(count_);
  m2_ += delta * (x - mean_);
}

double RunningStats::variance() const noexcept {
  return count_ < 2 ? 0.0 : m2_ / static_cast<double>(count_ - 1);
}

double RunningStats::stddev() const noexcept {
  return std::sqrt(variance());
}

double LatencyHistogram::upper_bound_us(std::size_t bucket) noexcept {
  return bucket < kBoundCount ? kUpperBoundsUs[bucket] : std::numeric_limits<double>::infinity();
}

double LatencyHistogram::lower_bound_us(std::size_t bucket) noexcept {
  if (bucket == 0) return 0.0;
  return kUpperBoundsUs[std::min(bucket, kBoundCount) - 1];
}

std::size_t LatencyHistogram::bucket_of(double us) noexcept {
  // NaN compares false everywhere; put it in the overflow bucket, where it is visible.
  if (std::isnan(us)) return kBoundCount;
  const auto* it = std::lower_bound(kUpperBoundsUs.begin(), kUpperBoundsUs.end(), us);
  return static_cast<std::size_t>(it - kUpperBoundsUs.begin());
}

void LatencyHistogram::add(double us) noexcept {
  ++buckets_[bucket_of(us)];
  ++count_;
  if (count_ == 1) {
    min_ = us;
    max_ = us;
  } else {
    min_ = std::min(min_, us);
    max_ = std::max(max_, us);
  }
}

double LatencyHistogram::percentile(double p) const noexcept {
  if (count_ == 0) return 0.0;
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(count_);
  double below = 0.0;  // values in the buckets before bucket i
  for (std::size_t i = 0; i < kBucketCount; ++i) {
    const auto n = static_cast<double>(buckets_[i]);
    if (n == 0.0) continue;
    if (below + n >= rank) {
      const double lo = lower_bound_us(i);
      const double hi = i < kBoundCount ? kUpperBoundsUs[i] : std::max(max_, lo);
      const double value = lo + (hi - lo) * (rank - below) / n;
      return std::clamp(value, min_, max_);
    }
    below += n;
  }
  return max_;
}

StatSummary LatencyStats::summary() const noexcept {
  StatSummary s;
  s.count = stats_.count();
  s.min = stats_.min();
  s.max = stats_.max();
  s.mean = stats_.mean();
  s.stddev = stats_.stddev();
  s.p50 = histogram_.percentile(50.0);
  s.p99 = histogram_.percentile(99.0);
  return s;
}

}  // namespace forklift::core
