#pragma once
// One scan of a Hokuyo UTM-30LX as it travels from the driver to perception: a plain struct with
// fixed storage (no allocation per scan), capture time on the host monotonic clock and units in the
// field names (ARCHITECTURE.md, message discipline).
#include <array>
#include <cmath>
#include <cstdint>

namespace forklift::hokuyo {

// UTM-30LX: steps 0..1080. Sized for the largest Hokuyo step count this project reads.
inline constexpr std::size_t kMaxSteps = 1081;
// ME/ND multi-echo: at most three echoes per step.
inline constexpr std::size_t kMaxEchoes = 3;

// Range error codes the sensor reports instead of a distance (values below DMIN, SCIP 2.0).
enum class RangeCode : std::uint8_t {
  kValid = 0,
  kNoObject = 1,
  kTooNear = 2,
  kInterference = 3,
  kOutOfRange = 4,
  kOther = 5,
};

struct ScanErrorCounters {
  std::uint64_t checksum = 0;     // lines that failed their checksum: the scan was dropped
  std::uint64_t malformed = 0;    // replies that did not parse (wrong echo, bad length, ...)
  std::uint64_t dropped = 0;      // scans dropped for any reason
  std::uint64_t resyncs = 0;      // times the decoder resynchronised on the stream
  std::uint64_t timeouts = 0;     // the sensor fell silent
  std::uint64_t reconnects = 0;   // the connection was re-opened
  std::uint64_t status_errors = 0;  // replies with a status other than 00 / 99
};

struct Scan {
  std::uint32_t sensor_id = 0;     // index of the sensor in the configuration
  std::uint64_t scan_counter = 0;  // scans published by this sensor's session, from 0
  double stamp_s = 0.0;            // capture time of step `first_step`, host monotonic seconds
  double publish_s = 0.0;          // when the driver published the scan, host monotonic seconds
  double time_increment_s = 0.0;   // capture time between two consecutive steps
  double angle_min_rad = 0.0;      // sensor-frame angle of ranges_m[0], counter-clockwise
  double angle_increment_rad = 0.0;
  double range_min_m = 0.0;
  double range_max_m = 0.0;
  std::uint32_t sensor_timestamp_ms = 0;  // raw 24-bit sensor timer at step 0
  std::uint16_t first_step = 0;           // SCIP step number of ranges_m[0]
  std::uint16_t count = 0;                // valid entries in the arrays below
  bool has_intensity = false;
  std::uint8_t echoes = 1;                // echoes per step held in extra_echoes_m (1 = none)
  // First echo per step in metres; NaN where the sensor reported an error code.
  std::array<float, kMaxSteps> ranges_m{};
  std::array<RangeCode, kMaxSteps> codes{};
  std::array<float, kMaxSteps> intensities{};  // valid when has_intensity
  // Second and third echoes (multi-echo modes); NaN where absent.
  std::array<std::array<float, kMaxEchoes - 1>, kMaxSteps> extra_echoes_m{};
  ScanErrorCounters errors{};  // the session's counters when this scan was published

  [[nodiscard]] double angle_of(std::size_t i) const {
    return angle_min_rad + static_cast<double>(i) * angle_increment_rad;
  }
  [[nodiscard]] double time_of(std::size_t i) const {
    return stamp_s + static_cast<double>(i) * time_increment_s;
  }
  [[nodiscard]] bool valid(std::size_t i) const {
    return codes[i] == RangeCode::kValid && std::isfinite(ranges_m[i]);
  }
  // A valid return inside the sensor's range limits (range_max_m 0: no upper limit).
  [[nodiscard]] bool in_range(std::size_t i) const {
    if (!valid(i)) return false;
    const double r = ranges_m[i];
    return r >= range_min_m && (range_max_m <= 0.0 || r <= range_max_m);
  }
};

}  // namespace forklift::hokuyo
