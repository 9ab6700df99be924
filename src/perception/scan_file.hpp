#pragma once
// Scan files: JSON Lines, one scan per line, with the fields of ROS sensor_msgs/LaserScan
// (CONTRACTS.md). Reading and writing happen at the edges (command line, recording, evaluation),
// never on the perception path, so these functions allocate freely and report errors as values.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hokuyo/scan.hpp"
#include "perception/scan_points.hpp"

namespace forklift::perception {

struct ScanRecord {
  std::unique_ptr<hokuyo::Scan> scan;  // large (fixed arrays): kept on the heap
  std::string frame;
  std::optional<Voi> voi;  // the line's own "voi": [x, y, r] (sensor frame)
};

struct ScanFile {
  std::vector<ScanRecord> scans;
  std::string error;  // "FILE:LINE: message" when reading failed; scans read so far are kept
  [[nodiscard]] bool ok() const { return error.empty(); }
};

// What a VOI may be, whether from a flag or a scan line: finite, within 1 km of the sensor, with a
// radius in (0, 50] m. The reason when it is not.
std::optional<std::string> voi_error(const Voi& voi);

// One JSON line (no newline) into a record; `error` receives the reason on failure.
std::optional<ScanRecord> parse_scan_line(const std::string& line, std::string& error);
ScanFile read_scan_file(const std::string& path);

// One scan as a JSON line (no trailing newline); invalid steps become null.
std::string scan_to_json_line(const hokuyo::Scan& scan, const std::string& frame,
                              const std::optional<Voi>& voi = std::nullopt);

}  // namespace forklift::perception
