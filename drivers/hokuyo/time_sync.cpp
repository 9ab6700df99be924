#include "hokuyo/time_sync.hpp"

#include <cmath>

namespace forklift::hokuyo {

std::int64_t unwrap_timer(std::uint32_t raw, std::int64_t reference_ms) {
  constexpr std::int64_t kMod = kTimerModulus;
  const std::int64_t r = static_cast<std::int64_t>(raw % kTimerModulus);
  // The candidate r + k * 2^24 nearest to the reference.
  const std::int64_t base = reference_ms - (((reference_ms % kMod) + kMod) % kMod);
  std::int64_t candidate = base + r;
  if (candidate - reference_ms > kMod / 2) candidate -= kMod;
  if (reference_ms - candidate > kMod / 2) candidate += kMod;
  return candidate;
}

bool TimeSync::add(std::uint32_t raw_ms, double host_sent_s, double host_received_s,
                   double reset_threshold_ms) {
  const double mid = 0.5 * (host_sent_s + host_received_s);
  std::int64_t sensor_ms = 0;
  if (count_ == 0) {
    sensor_ms = raw_ms % kTimerModulus;
  } else {
    const double predicted = sensor_ms_at(mid);
    sensor_ms = unwrap_timer(raw_ms, std::llround(predicted));
    if (std::fabs(static_cast<double>(sensor_ms) - predicted) > reset_threshold_ms) return false;
  }
  samples_[head_] = Sample{mid, sensor_ms};
  head_ = (head_ + 1) % kCapacity;
  if (count_ < kCapacity) ++count_;
  last_sensor_ms_ = sensor_ms;
  fit();
  return true;
}

void TimeSync::reset() {
  head_ = 0;
  count_ = 0;
  estimate_ = ClockEstimate{};
}

void TimeSync::fit() {
  // Oldest sample as the reference point keeps the sums well conditioned.
  const std::size_t oldest = (head_ + kCapacity - count_) % kCapacity;
  const double t_ref = samples_[oldest].host_s;
  const std::int64_t y_ref = samples_[oldest].sensor_ms;
  double sx = 0.0, sy = 0.0, t_min = 0.0, t_max = 0.0;
  for (std::size_t i = 0; i < count_; ++i) {
    const Sample& s = samples_[(oldest + i) % kCapacity];
    const double x = s.host_s - t_ref;
    sx += x;
    sy += static_cast<double>(s.sensor_ms - y_ref);
    t_min = i == 0 ? x : std::fmin(t_min, x);
    t_max = i == 0 ? x : std::fmax(t_max, x);
  }
  const double n = static_cast<double>(count_);
  const double mx = sx / n;
  const double my = sy / n;
  double rate = 1000.0;
  if (t_max - t_min >= min_drift_span_s_) {
    double sxx = 0.0, sxy = 0.0;
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& s = samples_[(oldest + i) % kCapacity];
      const double dx = s.host_s - t_ref - mx;
      sxx += dx * dx;
      sxy += dx * (static_cast<double>(s.sensor_ms - y_ref) - my);
    }
    if (sxx > 0.0) rate = sxy / sxx;
  }
  // sensor_ms = y_ref + my + rate * (host - t_ref - mx)
  estimate_.rate = rate;
  estimate_.offset_ms = static_cast<double>(y_ref) + my - rate * (t_ref + mx);
}

double TimeSync::sensor_ms_at(double host_s) const {
  return estimate_.offset_ms + estimate_.rate * host_s;
}

std::optional<double> TimeSync::host_time_of(std::uint32_t raw_ms, double host_hint_s) const {
  if (count_ == 0) return std::nullopt;
  const std::int64_t unwrapped = unwrap_timer(raw_ms, std::llround(sensor_ms_at(host_hint_s)));
  return (static_cast<double>(unwrapped) - estimate_.offset_ms) / estimate_.rate;
}

}  // namespace forklift::hokuyo
