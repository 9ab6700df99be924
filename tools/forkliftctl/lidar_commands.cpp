// forkliftctl lidar info / lidar scan: talk to one Hokuyo through the driver's own Session (the
// same code the daemon runs), by URL: tcp://HOST[:PORT], serial:///dev/ttyACM0, usb://SERIAL.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "forkliftctl/commands.hpp"
#include "hal/clock.hpp"
#include "hal/linux/libusb_enumerator.hpp"
#include "hokuyo/scan_pool.hpp"
#include "hokuyo/sensor_url.hpp"
#include "hokuyo/session.hpp"
#include "hokuyo/transport.hpp"

namespace forkliftctl {

namespace {

namespace hokuyo = forklift::hokuyo;

struct LidarOptions {
  std::string url;
  double timeout_s = 10.0;
  bool json = false;
  // scan
  std::size_t count = 1;
  std::string out;
  std::string svg;
  std::string frame = "laser";
  bool intensity = false;
};

// A scan as recorded: what the JSON Lines format needs.
struct Recorded {
  double stamp_s, angle_min, angle_increment, range_min, range_max, time_increment;
  std::uint64_t counter;
  std::uint32_t sensor_timestamp_ms;
  std::vector<float> ranges;  // NaN = no valid return
  std::vector<float> intensities;
};

// The transport for a URL; exit code 2 on a bad URL, 1 when USB cannot be enumerated.
struct Transport {
  hokuyo::StreamFactory factory;
  std::unique_ptr<forklift::hal::LibusbEnumerator> usb;
  int error_exit = 0;
};

Transport open_transport(const std::string& url) {
  Transport t;
  auto parsed = hokuyo::parse_sensor_url(url);
  if (!parsed) {
    std::cerr << "forkliftctl: error: bad lidar URL '" << url << "': " << parsed.error().what
              << '\n';
    t.error_exit = 2;
    return t;
  }
  hokuyo::TransportOptions options;
  if (parsed->kind == hokuyo::SensorUrl::Kind::kUsb) {
    auto usb = forklift::hal::LibusbEnumerator::open();
    if (!usb) {
      std::cerr << "forkliftctl: error: cannot list USB devices: " << usb.error().what << '\n';
      t.error_exit = 1;
      return t;
    }
    t.usb = std::move(usb).value();
    options.usb = t.usb.get();
  }
  t.factory = hokuyo::make_stream_factory(*parsed, options);
  return t;
}

std::string describe_failure(const hokuyo::Session& session) {
  const hokuyo::SessionStatus s = session.status();
  std::ostringstream out;
  out << "no answer from the sensor (state " << hokuyo::to_string(s.state);
  if (s.connect_failed) out << ", connecting failed: " << forklift::to_string(s.last_connect_error);
  if (s.last_error_status != forklift::hokuyo::scip::Status::kOk) {
    out << ", last status: " << hokuyo::scip::to_string(s.last_error_status);
  }
  out << ", timeouts " << s.errors.timeouts << ")";
  return out.str();
}

void print_lines(const char* title, const std::vector<std::pair<std::string, std::string>>& lines) {
  std::cout << title << ":\n";
  for (const auto& [k, v] : lines) std::cout << "  " << k << ": " << v << '\n';
}

nlohmann::json lines_json(const std::vector<std::pair<std::string, std::string>>& lines) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : lines) j[k] = v;
  return j;
}

int lidar_info(const LidarOptions& o) {
  Transport t = open_transport(o.url);
  if (t.error_exit != 0) return t.error_exit;
  hokuyo::SessionConfig config;
  config.stream = false;
  hokuyo::ScanPool<2> pool;
  hokuyo::Session session(config, t.factory, pool);
  forklift::hal::MonotonicClock clock;
  const double give_up = clock.now() + o.timeout_s;
  while (session.state() != hokuyo::SessionState::kReady && clock.now() < give_up) {
    session.wait_for_input(0.005);
    session.step(clock.now());
  }
  if (session.state() != hokuyo::SessionState::kReady) {
    std::cerr << "forkliftctl: error: lidar info " << o.url << ": " << describe_failure(session)
              << '\n';
    return 1;
  }
  const hokuyo::SensorInfo& info = session.info();
  if (o.json) {
    nlohmann::json j;
    j["url"] = o.url;
    j["vendor"] = info.vendor;
    j["product"] = info.product;
    j["firmware"] = info.firmware;
    j["protocol"] = info.protocol;
    j["serial"] = info.serial;
    j["version"] = lines_json(info.version);
    j["parameters"] = lines_json(info.parameters);
    j["status"] = lines_json(info.status);
    std::cout << j.dump() << '\n';
    return 0;
  }
  std::cout << "vendor:   " << info.vendor << '\n'
            << "product:  " << info.product << '\n'
            << "firmware: " << info.firmware << '\n'
            << "serial:   " << info.serial << '\n'
            << "protocol: " << info.protocol << '\n';
  print_lines("parameters (PP)", info.parameters);
  print_lines("status (II)", info.status);
  return 0;
}

Recorded record(const hokuyo::Scan& s) {
  Recorded r{s.stamp_s,
             s.angle_min_rad,
             s.angle_increment_rad,
             s.range_min_m,
             s.range_max_m,
             s.time_increment_s,
             s.scan_counter,
             s.sensor_timestamp_ms,
             {},
             {}};
  r.ranges.reserve(s.count);
  for (std::size_t i = 0; i < s.count; ++i) {
    r.ranges.push_back(s.valid(i) ? s.ranges_m[i] : std::nanf(""));
  }
  if (s.has_intensity) r.intensities.assign(s.intensities.begin(), s.intensities.begin() + s.count);
  return r;
}

double mm(float metres) {
  return std::round(static_cast<double>(metres) * 1000.0) / 1000.0;
}

// One line of CONTRACTS.md's scan format (plus the driver's own fields).
std::string json_line(const Recorded& r, const std::string& frame, std::uint32_t sensor_id) {
  nlohmann::json j;
  j["stamp"] = r.stamp_s;
  j["frame"] = frame;
  j["angle_min"] = r.angle_min;
  j["angle_increment"] = r.angle_increment;
  j["range_min"] = r.range_min;
  j["range_max"] = r.range_max;
  nlohmann::json ranges = nlohmann::json::array();
  for (const float v : r.ranges) {
    if (std::isfinite(v)) {
      ranges.push_back(mm(v));
    } else {
      ranges.push_back(nullptr);
    }
  }
  j["ranges"] = std::move(ranges);
  if (!r.intensities.empty()) j["intensities"] = r.intensities;
  j["time_increment"] = r.time_increment;
  j["scan_counter"] = r.counter;
  j["sensor_id"] = sensor_id;
  j["sensor_timestamp_ms"] = r.sensor_timestamp_ms;
  return j.dump();
}

// The scan seen from above: x forward is up, y left is left; range rings, the field of view and
// the sensor at the centre.
std::string svg_of(const Recorded& r, const std::string& frame) {
  double extent = 1.0;
  for (const float v : r.ranges) {
    if (std::isfinite(v)) extent = std::max(extent, static_cast<double>(v));
  }
  const double ring = extent <= 5.0 ? 0.5 : extent <= 12.0 ? 1.0 : 5.0;
  extent = std::ceil(extent / ring) * ring;
  constexpr double kSize = 800.0;
  const double scale = (kSize / 2.0 - 20.0) / extent;
  const auto px = [&](double x_m, double y_m) {
    return std::pair<double, double>{kSize / 2.0 - y_m * scale, kSize / 2.0 - x_m * scale};
  };
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kSize << "\" height=\"" << kSize
    << "\" viewBox=\"0 0 " << kSize << ' ' << kSize << "\">\n";
  s << "<title>" << frame << " scan " << r.counter << " at " << r.stamp_s << " s</title>\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<g id=\"rings\" fill=\"none\" stroke=\"#ccc\">\n";
  for (double d = ring; d <= extent + 1e-9; d += ring) {
    s << "<circle cx=\"" << kSize / 2 << "\" cy=\"" << kSize / 2 << "\" r=\"" << d * scale
      << "\"/><text x=\"" << kSize / 2 + 3 << "\" y=\"" << kSize / 2 - d * scale - 2
      << "\" font-size=\"10\" fill=\"#888\" stroke=\"none\">" << d << " m</text>\n";
  }
  s << "</g>\n<g id=\"fov\" stroke=\"#8ac\">\n";
  const double angle_max =
      r.angle_min +
      r.angle_increment * static_cast<double>(r.ranges.empty() ? 0 : r.ranges.size() - 1);
  for (const double a : {r.angle_min, angle_max}) {
    const auto [x, y] = px(extent * std::cos(a), extent * std::sin(a));
    s << "<line x1=\"" << kSize / 2 << "\" y1=\"" << kSize / 2 << "\" x2=\"" << x << "\" y2=\"" << y
      << "\"/>\n";
  }
  s << "</g>\n<g id=\"points\" fill=\"#c22\">\n";
  for (std::size_t i = 0; i < r.ranges.size(); ++i) {
    const float v = r.ranges[i];
    if (!std::isfinite(v)) continue;
    const double a = r.angle_min + r.angle_increment * static_cast<double>(i);
    const auto [x, y] = px(v * std::cos(a), v * std::sin(a));
    s << "<circle cx=\"" << x << "\" cy=\"" << y << "\" r=\"1.5\"/>\n";
  }
  s << "</g>\n<g id=\"sensor\"><circle cx=\"" << kSize / 2 << "\" cy=\"" << kSize / 2
    << "\" r=\"6\" fill=\"#226\"/><line x1=\"" << kSize / 2 << "\" y1=\"" << kSize / 2 << "\" x2=\""
    << kSize / 2 << "\" y2=\"" << kSize / 2 - 18
    << "\" stroke=\"#226\" stroke-width=\"3\"/></g>\n</svg>\n";
  return s.str();
}

int lidar_scan(const LidarOptions& o) {
  if (o.count == 0) {
    std::cerr << "forkliftctl: error: --count must be at least 1\n";
    return 2;
  }
  Transport t = open_transport(o.url);
  if (t.error_exit != 0) return t.error_exit;
  hokuyo::SessionConfig config;
  config.mode = o.intensity ? hokuyo::ScanMode::kRangeIntensity : hokuyo::ScanMode::kRange;
  hokuyo::ScanPool<8> pool;
  hokuyo::Session session(config, t.factory, pool);
  forklift::hal::MonotonicClock clock;
  const double give_up = clock.now() + o.timeout_s + static_cast<double>(o.count) * 0.05;
  std::vector<Recorded> scans;
  scans.reserve(o.count);
  while (scans.size() < o.count && clock.now() < give_up) {
    session.wait_for_input(0.005);
    session.step(clock.now());
    while (const hokuyo::Scan* s = pool.front()) {
      if (scans.size() < o.count) scans.push_back(record(*s));
      pool.release();
    }
  }
  if (scans.size() < o.count) {
    std::cerr << "forkliftctl: error: lidar scan " << o.url << ": got " << scans.size() << " of "
              << o.count << " scans: " << describe_failure(session) << '\n';
    return 1;
  }
  if (!o.out.empty()) {
    std::ofstream out(o.out);
    for (const Recorded& r : scans) out << json_line(r, o.frame, config.sensor_id) << '\n';
    if (!out) {
      std::cerr << "forkliftctl: error: cannot write " << o.out << '\n';
      return 1;
    }
  }
  if (!o.svg.empty()) {
    std::ofstream out(o.svg);
    out << svg_of(scans.back(), o.frame);
    if (!out) {
      std::cerr << "forkliftctl: error: cannot write " << o.svg << '\n';
      return 1;
    }
  }
  const hokuyo::SessionStatus status = session.status();
  const double span = scans.back().stamp_s - scans.front().stamp_s;
  std::size_t valid = 0;
  for (const float v : scans.back().ranges) valid += std::isfinite(v) ? 1 : 0;
  std::cout << scans.size() << " scans of " << scans.back().ranges.size() << " ranges (" << valid
            << " valid in the last)";
  if (scans.size() > 1 && span > 0.0) {
    std::cout << ", " << std::fixed << std::setprecision(1)
              << static_cast<double>(scans.back().counter - scans.front().counter) / span << " Hz";
  }
  std::cout << std::defaultfloat << "; clock drift " << std::setprecision(3)
            << status.clock.drift_ppm() << " ppm; errors: checksum " << status.errors.checksum
            << ", dropped " << status.errors.dropped << ", timeouts " << status.errors.timeouts
            << ", reconnects " << status.errors.reconnects << '\n';
  return 0;
}

}  // namespace

void add_lidar_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* lidar = command_group(app, "lidar", "talk to a Hokuyo range finder directly");

  auto info = std::make_shared<LidarOptions>();
  CLI::App* info_cmd = lidar->add_subcommand(
      "info", "print vendor, product, firmware, serial, protocol and the PP / II parameters");
  info_cmd->add_option("--url", info->url, "tcp://HOST[:PORT], serial:///dev/ttyACM0, usb://SERIAL")
      ->required();
  info_cmd->add_option("--timeout", info->timeout_s, "give up after this many seconds");
  info_cmd->add_flag("--json", info->json, "one JSON object instead of text");
  registry.on(info_cmd, [info] { return lidar_info(*info); });

  auto scan = std::make_shared<LidarOptions>();
  CLI::App* scan_cmd =
      lidar->add_subcommand("scan", "record scans as JSON Lines and draw the last one as SVG");
  scan_cmd->add_option("--url", scan->url, "tcp://HOST[:PORT], serial:///dev/ttyACM0, usb://SERIAL")
      ->required();
  scan_cmd->add_option("--count", scan->count, "scans to record (default 1)");
  scan_cmd->add_option("--out", scan->out, "JSON Lines file (CONTRACTS.md scan format)");
  scan_cmd->add_option("--svg", scan->svg, "SVG drawing of the last scan");
  scan_cmd->add_option("--frame", scan->frame, "frame name written to each scan (default laser)");
  scan_cmd->add_flag("--intensity", scan->intensity, "ME instead of MD: record intensities too");
  scan_cmd->add_option("--timeout", scan->timeout_s, "seconds to wait beyond the scans' own time");
  registry.on(scan_cmd, [scan] { return lidar_scan(*scan); });
}

}  // namespace forkliftctl
