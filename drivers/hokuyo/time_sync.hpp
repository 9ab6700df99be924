#pragma once
// Maps the sensor's 24-bit millisecond timer onto the host monotonic clock.
//
// Samples pair a TM1 reading (sensor ms, unwrapped) with the host midpoint of its request and
// reply. A least-squares line sensor_ms = a + b * (host_s - t_ref) over the newest samples gives
// the offset and the drift (b / 1000 - 1); while the samples span less than min_drift_span_s the
// drift is not observable and b is held at its nominal 1000 ms/s. Quantisation of the timer to
// whole milliseconds averages out because consecutive exchanges fall at different phases of the
// millisecond; the remaining bias (the floor) is the same for TM1 readings and scan timestamps,
// so it cancels when a scan timestamp is mapped back. Pure arithmetic, fixed storage.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace forklift::hokuyo {

inline constexpr std::uint32_t kTimerModulus = 1U << 24;  // the sensor timer wraps after 2^24 ms

// Unwraps a 24-bit counter against a reference value (the nearest candidate wins), so it works
// across any number of wraps as long as the reference is within 2^23 ms (2.3 h) of the truth.
[[nodiscard]] std::int64_t unwrap_timer(std::uint32_t raw, std::int64_t reference_ms);

struct ClockEstimate {
  double offset_ms = 0.0;  // sensor ms at host time 0 (a - b * t_ref)
  double rate = 1000.0;    // sensor ms per host second
  [[nodiscard]] double drift_ppm() const { return (rate / 1000.0 - 1.0) * 1e6; }
};

class TimeSync {
 public:
  static constexpr std::size_t kCapacity = 64;

  explicit TimeSync(double min_drift_span_s = 5.0) : min_drift_span_s_(min_drift_span_s) {}

  // Adds a TM1 exchange: the raw timer value and the host times the request left and the reply
  // was complete. Returns false (and keeps the sample out) when it contradicts the current
  // estimate by more than `reset_threshold_ms`: the caller then knows the sensor timer restarted
  // and calls reset() before adding again.
  bool add(std::uint32_t raw_ms, double host_sent_s, double host_received_s,
           double reset_threshold_ms = 50.0);
  void reset();

  [[nodiscard]] bool valid() const { return count_ > 0; }
  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] ClockEstimate estimate() const { return estimate_; }
  // Sensor ms predicted at a host time (unwrapped).
  [[nodiscard]] double sensor_ms_at(double host_s) const;
  // Host time of a raw timer value, unwrapped against the prediction at host_hint_s (e.g. when
  // the scan arrived). nullopt before the first sample.
  [[nodiscard]] std::optional<double> host_time_of(std::uint32_t raw_ms, double host_hint_s) const;

 private:
  struct Sample {
    double host_s;
    std::int64_t sensor_ms;
  };
  void fit();

  double min_drift_span_s_;
  std::array<Sample, kCapacity> samples_{};
  std::size_t head_ = 0;  // next slot to write
  std::size_t count_ = 0;
  std::int64_t last_sensor_ms_ = 0;
  ClockEstimate estimate_{};
};

}  // namespace forklift::hokuyo
