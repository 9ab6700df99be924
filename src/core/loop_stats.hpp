#pragma once
// Loop timing statistics, allocation-free so the loop thread can update them every cycle.
#include <array>
#include <cstddef>
#include <cstdint>

namespace forklift::core {

// Running count, min, max, mean and standard deviation (Welford's update: no catastrophic
// cancellation, O(1) memory).
class RunningStats {
 public:
  void add(double x) noexcept;
  void reset() noexcept { *this = RunningStats{}; }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  // min, max and mean are 0 when empty.
  [[nodiscard]] double min() const noexcept { return count_ == 0 ? 0.0 : min_; }
  [[nodiscard]] double max() const noexcept { return count_ == 0 ? 0.0 : max_; }
  [[nodiscard]] double mean() const noexcept { return mean_; }
  // Sample variance / standard deviation (divides by n - 1); 0 with fewer than two values.
  [[nodiscard]] double variance() const noexcept;
  [[nodiscard]] double stddev() const noexcept;

 private:
  std::uint64_t count_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;  // sum of squared deviations from the running mean
  double min_ = 0.0;
  double max_ = 0.0;
};

// Fixed-bucket latency histogram in microseconds. Upper bounds follow 1-2-5 per decade from 1 us to
// 1 s: 1, 2, 5, 10, 20, 50, ..., 200000, 500000, 1000000 us (19 bounds), plus an overflow bucket
// for anything above 1 s. Bucket i holds values in (bound[i-1], bound[i]]; bucket 0 holds [0, 1] us
// and also negative values (clamped to 0).
class LatencyHistogram {
 public:
  static constexpr std::size_t kBoundCount = 19;
  static constexpr std::size_t kBucketCount = kBoundCount + 1;  // + overflow
  static constexpr std::array<double, kBoundCount> kUpperBoundsUs = {
      1,    2,    5,     10,    20,    50,     100,    200,    500,    1000,
      2000, 5000, 10000, 20000, 50000, 100000, 200000, 500000, 1000000};

  // Upper bound of bucket i in microseconds; +infinity for the overflow bucket.
  [[nodiscard]] static double upper_bound_us(std::size_t bucket) noexcept;
  // Lower bound of bucket i (0 for the first).
  [[nodiscard]] static double lower_bound_us(std::size_t bucket) noexcept;
  // The bucket a value falls in.
  [[nodiscard]] static std::size_t bucket_of(double us) noexcept;

  void add(double us) noexcept;
  void reset() noexcept { *this = LatencyHistogram{}; }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] double max() const noexcept { return count_ == 0 ? 0.0 : max_; }
  [[nodiscard]] double min() const noexcept { return count_ == 0 ? 0.0 : min_; }
  [[nodiscard]] const std::array<std::uint64_t, kBucketCount>& buckets() const noexcept {
    return buckets_;
  }

  // The p-th percentile (p in [0, 100]) estimated from the buckets: find the bucket holding rank
  // p/100 * count, interpolate linearly inside it, and clamp to the observed [min, max] (the
  // overflow bucket's upper edge is the observed max). 0 when empty.
  [[nodiscard]] double percentile(double p) const noexcept;

 private:
  std::array<std::uint64_t, kBucketCount> buckets_{};
  std::uint64_t count_ = 0;
  double min_ = 0.0;
  double max_ = 0.0;
};

struct StatSummary {
  std::uint64_t count = 0;
  double min = 0.0;
  double max = 0.0;
  double mean = 0.0;
  double stddev = 0.0;
  double p50 = 0.0;
  double p99 = 0.0;
};

// Welford statistics plus histogram of one measured quantity (e.g. wake lateness in us).
class LatencyStats {
 public:
  void add(double us) noexcept {
    stats_.add(us);
    histogram_.add(us);
  }
  void reset() noexcept {
    stats_.reset();
    histogram_.reset();
  }
  [[nodiscard]] const RunningStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const LatencyHistogram& histogram() const noexcept { return histogram_; }
  [[nodiscard]] StatSummary summary() const noexcept;

 private:
  RunningStats stats_;
  LatencyHistogram histogram_;
};

struct LoopStatsSnapshot {
  std::uint64_t cycles = 0;                 // completed cycles, warm-up included (= heartbeat)
  std::uint64_t overruns = 0;               // measured cycles whose end passed the next deadline
  std::uint64_t skipped_cycles = 0;         // whole periods skipped because of those overruns
  std::uint64_t loop_heap_allocations = 0;  // operator new calls on the loop thread after warm-up
  double period_us = 0.0;
  StatSummary wake_lateness_us;  // wake time - deadline, measured cycles only
  StatSummary exec_us;           // step duration, measured cycles only
  std::array<std::uint64_t, LatencyHistogram::kBucketCount> lateness_histogram{};
  std::array<std::uint64_t, LatencyHistogram::kBucketCount> exec_histogram{};
};

}  // namespace forklift::core
