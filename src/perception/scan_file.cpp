#include "perception/scan_file.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>

#include "hal/input_file.hpp"

namespace forklift::perception {

using nlohmann::json;

namespace {
// A range or intensity is stored as float: anything beyond these is refused before narrowing
// (1e300 as float is undefined behaviour). 1 km is far beyond any LIDAR's reach.
constexpr double kMaxRangeM = 1000.0;
constexpr double kMaxIntensity = 1e9;
constexpr double kMaxCoordinateM = 1000.0;
constexpr double kMaxVoiRadiusM = 50.0;

std::string number_text(double v) {
  return json(v).dump();
}
}  // namespace

std::optional<std::string> voi_error(const Voi& v) {
  if (!std::isfinite(v.x_m) || !std::isfinite(v.y_m) || std::abs(v.x_m) > kMaxCoordinateM ||
      std::abs(v.y_m) > kMaxCoordinateM) {
    return "the VOI's centre must be finite and within 1000 m";
  }
  if (!(v.radius_m > 0.0 && v.radius_m <= kMaxVoiRadiusM)) {
    return "the VOI's radius must be in (0, 50] m, not " + number_text(v.radius_m);
  }
  return std::nullopt;
}

std::optional<ScanRecord> parse_scan_line(const std::string& line, std::string& error) {
  const json j = json::parse(line, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    error = "not a JSON object";
    return std::nullopt;
  }
  const auto number = [&](const char* key, double& out) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number()) {
      error = std::string("missing or non-numeric \"") + key + "\"";
      return false;
    }
    out = it->get<double>();
    if (!std::isfinite(out)) {
      error = std::string("\"") + key + "\" must be finite";
      return false;
    }
    return true;
  };
  ScanRecord rec;
  rec.scan = std::make_unique<hokuyo::Scan>();
  hokuyo::Scan& s = *rec.scan;
  if (!number("angle_min", s.angle_min_rad) || !number("angle_increment", s.angle_increment_rad)) {
    return std::nullopt;
  }
  if (j.contains("stamp") && !number("stamp", s.stamp_s)) return std::nullopt;
  if (j.contains("range_min") && !number("range_min", s.range_min_m)) return std::nullopt;
  if (j.contains("range_max") && !number("range_max", s.range_max_m)) return std::nullopt;
  if (!(s.angle_increment_rad > 0.0 && s.angle_increment_rad <= 0.5) ||
      std::abs(s.angle_min_rad) > 2.0 * std::numbers::pi) {
    error = "\"angle_min\" must be within +-2 pi and \"angle_increment\" in (0, 0.5] rad";
    return std::nullopt;
  }
  if (!(s.range_min_m >= 0.0 && s.range_min_m <= s.range_max_m && s.range_max_m <= kMaxRangeM)) {
    error = "\"range_min\" and \"range_max\" must satisfy 0 <= min <= max <= 1000 m";
    return std::nullopt;
  }
  if (j.contains("frame") && j["frame"].is_string()) rec.frame = j["frame"].get<std::string>();
  const auto ranges = j.find("ranges");
  if (ranges == j.end() || !ranges->is_array()) {
    error = "missing \"ranges\" array";
    return std::nullopt;
  }
  if (ranges->size() > hokuyo::kMaxSteps) {
    error = "more than " + std::to_string(hokuyo::kMaxSteps) + " ranges";
    return std::nullopt;
  }
  s.count = static_cast<std::uint16_t>(ranges->size());
  for (std::size_t i = 0; i < ranges->size(); ++i) {
    const json& r = (*ranges)[i];
    if (r.is_null()) {
      s.ranges_m[i] = std::numeric_limits<float>::quiet_NaN();
      s.codes[i] = hokuyo::RangeCode::kNoObject;
    } else if (r.is_number()) {
      const double v = r.get<double>();
      if (!(v >= 0.0 && v <= kMaxRangeM)) {
        error = "ranges[" + std::to_string(i) + "] = " + number_text(v) +
                " is not a range (0 to 1000 m, or null)";
        return std::nullopt;
      }
      s.ranges_m[i] = static_cast<float>(v);
      s.codes[i] = hokuyo::RangeCode::kValid;
    } else {
      error = "ranges[" + std::to_string(i) + "] is neither a number nor null";
      return std::nullopt;
    }
  }
  if (const auto it = j.find("intensities"); it != j.end() && it->is_array()) {
    if (it->size() != ranges->size()) {
      error = "\"intensities\" and \"ranges\" differ in length";
      return std::nullopt;
    }
    for (std::size_t i = 0; i < it->size(); ++i) {
      const double v = (*it)[i].is_number() ? (*it)[i].get<double>() : 0.0;
      if (!(v >= 0.0 && v <= kMaxIntensity)) {
        error = "intensities[" + std::to_string(i) + "] = " + number_text(v) +
                " is not an intensity (0 to 1e9)";
        return std::nullopt;
      }
      s.intensities[i] = static_cast<float>(v);
    }
    s.has_intensity = true;
  }
  if (const auto it = j.find("voi"); it != j.end()) {
    if (!it->is_array() || it->size() != 3 || !(*it)[0].is_number() || !(*it)[1].is_number() ||
        !(*it)[2].is_number()) {
      error = "\"voi\" must be [x, y, r]";
      return std::nullopt;
    }
    rec.voi = Voi{(*it)[0].get<double>(), (*it)[1].get<double>(), (*it)[2].get<double>()};
    if (auto why = voi_error(*rec.voi)) {
      error = "\"voi\": " + *why;
      return std::nullopt;
    }
  }
  return rec;
}

ScanFile read_scan_file(const std::string& path) {
  ScanFile file;
  if (auto problem = hal::input_file_problem(path, "scan file")) {
    file.error = path + ": " + *problem;
    return file;
  }
  std::ifstream in(path);
  if (!in) {
    file.error = path + ": cannot open";
    return file;
  }
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::string why;
    auto rec = parse_scan_line(line, why);
    if (!rec) {
      file.error = path + ":" + std::to_string(number) + ": " + why;
      return file;
    }
    file.scans.push_back(std::move(*rec));
  }
  return file;
}

std::string scan_to_json_line(const hokuyo::Scan& scan, const std::string& frame,
                              const std::optional<Voi>& voi) {
  json j;
  j["stamp"] = scan.stamp_s;
  j["frame"] = frame;
  j["angle_min"] = scan.angle_min_rad;
  j["angle_increment"] = scan.angle_increment_rad;
  j["range_min"] = scan.range_min_m;
  j["range_max"] = scan.range_max_m;
  json ranges = json::array();
  json intensities = json::array();
  for (std::size_t i = 0; i < scan.count; ++i) {
    if (scan.valid(i)) {
      ranges.push_back(scan.ranges_m[i]);
    } else {
      ranges.push_back(nullptr);
    }
    if (scan.has_intensity) intensities.push_back(scan.intensities[i]);
  }
  j["ranges"] = std::move(ranges);
  if (scan.has_intensity) j["intensities"] = std::move(intensities);
  if (voi) j["voi"] = {voi->x_m, voi->y_m, voi->radius_m};
  return j.dump();
}

}  // namespace forklift::perception
