#pragma once
// forkliftctl replay DIR: re-runs a recording (app/recorder.hpp) offline, as fast as it can: every
// recorded scan through perception::ScanProcessor under the request it was processed with, then
// every recorded tick through Autonomy (odometry, the pose history, detection placement, the
// mission and its filters) fed the recorded feedback, the re-computed detections of the scans the
// loop took that tick, the recorded mission calls, and plans and calibration fits re-computed
// here and delivered at the tick they arrived. Each re-computed detection and each tick's
// decisions are compared with the recorded ones; the same build must reproduce them exactly.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace forklift::app {

struct ReplayDifference {
  std::string kind;         // "detection", "decision", "call", "missing scan"
  std::uint64_t cycle = 0;  // the tick (for detections: the scan counter)
  nlohmann::json recorded;
  nlohmann::json replayed;
};

struct ReplayReport {
  std::string source;  // "forkliftd" or "lock-step"
  std::uint64_t cycles = 0;
  std::uint64_t scans = 0;
  std::uint64_t calls = 0;
  std::uint64_t missions_started = 0;
  std::uint64_t detections = 0;  // scans in which perception found a pallet or a bed
  std::uint64_t detection_differences = 0;
  std::uint64_t decision_differences = 0;
  std::uint64_t missing_scans = 0;      // ticks took a scan the recording does not hold
  std::vector<ReplayDifference> first;  // the first differences, at most max_listed
  double recorded_s = 0.0;              // loop time from the first to the last tick
  double wall_s = 0.0;                  // this replay's own time
  // What the files' tails and any damage cost (a power cut leaves a torn last record).
  std::size_t torn_tail_bytes = 0;
  std::uint64_t unreadable_lines = 0;
  std::vector<std::string> notes;
  // False when the run's beginning was rotated away: only detections could be compared.
  bool decisions_compared = true;
  [[nodiscard]] bool identical() const {
    return detection_differences == 0 && decision_differences == 0 && missing_scans == 0;
  }
};

// Throws std::runtime_error when DIR holds no recording (no loop file, or no start line).
ReplayReport replay_recording(const std::string& dir, std::size_t max_listed = 20);

nlohmann::json replay_report_to_json(const ReplayReport& report);

}  // namespace forklift::app
