#pragma once
// Writing a calibration result back into a configuration file that people edit by hand: the file
// is changed line by line, so its comments, order and spacing stay as they were, and the result is
// checked (parsed, the written values read back) before it replaces the original.
#include <string>

#include "hal/result.hpp"

namespace forklift::app {

// The edit's errors (Error::what).
inline constexpr const char* kEditNoLidarTable =
    "config edit: the file has no [lidar.NAME] table for this LIDAR";  // kNotFound
inline constexpr const char* kEditBadArgument =
    "config edit: non-finite value or bad LIDAR name";  // kInvalidArgument
inline constexpr const char* kEditWouldNotParse =
    "config edit: the edited file would not parse; left unchanged";  // kMalformed
inline constexpr const char* kEditNotReadBack =
    "config edit: the edited file does not read back the written values; left unchanged";
inline constexpr const char* kEditRead = "config edit: cannot read the file";    // kIo
inline constexpr const char* kEditWrite = "config edit: cannot write the file";  // kIo

// Sets `mount_y_m` and `mount_yaw_deg` of the table [lidar.LIDAR] (e.g. lidar = "tine") in the
// TOML file at `path`. A key already in the table has its value replaced and the rest of its line
// (a trailing comment) kept; a missing one is inserted after the table's last key line. Values are
// printed with 6 decimals (metres: 1 um) and 4 (degrees: 2 urad). The new text must parse as a
// configuration (app::parse_config) and give back the printed values, or the file is left
// untouched; it then replaces the file atomically (a temporary file in the same folder, renamed
// over it; a symbolic link's target is the file edited), with the original's mode (and owner when
// the caller may set it). The table must be a [lidar.LIDAR] header: keys given as dotted keys or
// an inline table elsewhere are not found (kNotFound). `diff_out`, when given, receives the change
// as a unified diff without context (empty when the values were already there).
Result<void> set_lidar_mount_keys(const std::string& path, const std::string& lidar,
                                  double mount_y_m, double mount_yaw_deg, std::string* diff_out);

}  // namespace forklift::app
