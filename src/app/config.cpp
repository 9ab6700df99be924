#include "app/config.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <fstream>
#include <set>
#include <sstream>
#include <utility>

#include "hal/input_file.hpp"
#include "hal/linux/gpiod_lines.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"

namespace forklift::app {

geometry::Mount default_mount(std::string_view name) {
  if (name == "left") return {0.0, 0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
  if (name == "right") return {0.0, -0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
  return {1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
}

namespace {

constexpr std::size_t kMaxStringValue = 4096;        // a URL, a path, a group name
constexpr std::uintmax_t kMaxConfigBytes = 1 << 20;  // the shipped files are a few kilobytes

// One TOML table being read into a struct. Remembers which keys were read so that anything left
// over is reported as unknown (a typo must not silently fall back to a default).
class TableReader {
 public:
  TableReader(const toml::table& table, std::string name, const std::string& file)
      : table_(table), name_(std::move(name)), file_(file) {}

  template <typename T>
  void read(const char* key, T& out) {
    seen_.insert(key);
    const toml::node* node = table_.get(key);
    if (node == nullptr) return;
    out = convert<T>(*node, key);
  }

  template <typename T>
  void require(const char* key, T& out) {
    if (table_.get(key) == nullptr) {
      fail(table_.source(), fmt::format("missing required key '{}'", qualified(key)));
    }
    read(key, out);
  }

  // A number a truck can have: within [lo, hi], or (lo, hi] when `lo_open` (rates, timeouts and
  // limits that must not be 0). Infinity and NaN are outside every range.
  template <typename T>
  void read_in(const char* key, T& out, T lo, T hi, bool lo_open = false) {
    // Integers are read wide and checked before they are narrowed to the field's type.
    using Wide = std::conditional_t<std::is_integral_v<T>, std::int64_t, T>;
    Wide value = out;
    read(key, value);
    const toml::node* node = table_.get(key);
    if (node == nullptr) return;
    const bool above = lo_open ? value > Wide{lo} : value >= Wide{lo};
    if (!(above && value <= Wide{hi})) {
      fail(node->source(), fmt::format("'{}' = {} must be in {}{}, {}]", qualified(key), value,
                                       lo_open ? '(' : '[', lo, hi));
    }
    out = static_cast<T>(value);
  }
  void read_positive(const char* key, double& out, double hi) { read_in(key, out, 0.0, hi, true); }

  [[nodiscard]] const toml::node* node(const char* key) const { return table_.get(key); }
  // Marks a key as known without reading it (sub-tables read by their own TableReader).
  void known(const char* key) { seen_.insert(key); }

  void reject_unknown() const {
    for (const auto& [key, value] : table_) {
      if (seen_.count(std::string(key.str())) == 0) {
        fail(key.source(), fmt::format("unknown key '{}'", qualified(key.str())));
      }
    }
  }

  [[noreturn]] void fail(const toml::source_region& where, const std::string& message) const {
    throw ConfigError(file_, where.begin.line == 0 ? 1 : where.begin.line,
                      where.begin.column == 0 ? 1 : where.begin.column, message);
  }

 private:
  [[nodiscard]] std::string qualified(std::string_view key) const {
    return name_.empty() ? std::string(key) : fmt::format("{}.{}", name_, key);
  }

  template <typename T>
  T convert(const toml::node& node, const char* key) const {
    if constexpr (std::is_same_v<T, bool>) {
      if (auto v = node.value_exact<bool>()) return *v;
      type_error(node, key, "a boolean");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (auto v = node.value_exact<std::string>()) {
        // Error messages quote values: a huge one is refused without being echoed.
        if (v->size() > kMaxStringValue) {
          fail(node.source(), fmt::format("'{}' is {} characters long (at most {})", qualified(key),
                                          v->size(), kMaxStringValue));
        }
        return *v;
      }
      type_error(node, key, "a string");
    } else if constexpr (std::is_same_v<T, double>) {
      if (node.is_floating_point() || node.is_integer()) return *node.value<double>();
      type_error(node, key, "a number");
    } else if constexpr (std::is_integral_v<T>) {
      auto v = node.value_exact<std::int64_t>();
      if (!v) type_error(node, key, "an integer");
      if (!std::in_range<T>(*v)) {
        fail(node.source(), fmt::format("'{}' = {} is out of range", qualified(key), *v));
      }
      return static_cast<T>(*v);
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      const toml::array* array = node.as_array();
      if (array == nullptr) type_error(node, key, "an array of integers");
      std::vector<int> out;
      for (const toml::node& element : *array) {
        auto v = element.value_exact<std::int64_t>();
        if (!v || *v < 0 || *v > 4095) {
          fail(element.source(),
               fmt::format("'{}' must hold CPU numbers (0..4095)", qualified(key)));
        }
        out.push_back(static_cast<int>(*v));
      }
      return out;
    }
  }

  [[noreturn]] void type_error(const toml::node& node, const char* key, const char* wanted) const {
    fail(node.source(),
         fmt::format("'{}' must be {}, not {}", qualified(key), wanted,
                     toml::impl::node_type_friendly_names[static_cast<int>(node.type())]));
  }

  const toml::table& table_;
  std::string name_;
  const std::string& file_;
  std::set<std::string> seen_;
};

// The sub-table `name` of `parent`, or an empty table when absent. A non-table is an error.
const toml::table& section(TableReader& parent, const char* name) {
  static const toml::table kEmpty;
  parent.known(name);
  const toml::node* node = parent.node(name);
  if (node == nullptr) return kEmpty;
  if (!node->is_table()) parent.fail(node->source(), fmt::format("'{}' must be a table", name));
  return *node->as_table();
}

// One of a fixed set of words.
std::string read_choice(TableReader& table, const char* key, const std::string& fallback,
                        std::initializer_list<const char*> choices, const std::string& qualified) {
  std::string value = fallback;
  table.read(key, value);
  for (const char* c : choices) {
    if (value == c) return value;
  }
  std::string list;
  for (const char* c : choices) list += (list.empty() ? "" : ", ") + std::string(c);
  table.fail(table.node(key)->source(),
             fmt::format("'{}' = \"{}\" is not one of {}", qualified, value, list));
}

// A GPIO line: the libgpiod URL syntax, or "sim:NAME". Empty when absent.
void read_gpio_line(TableReader& gpio, const char* key, bool required, std::string& out) {
  if (required) {
    gpio.require(key, out);
  } else {
    gpio.read(key, out);
  }
  if (out.empty() && !required) return;
  if (out == std::string("sim:") + key) return;
  if (out.rfind("sim:", 0) == 0) {
    gpio.fail(gpio.node(key)->source(),
              fmt::format("'gpio.{}' = \"{}\": the simulated line is \"sim:{}\"", key, out, key));
  }
  if (auto url = hal::parse_gpio_line_url(out); !url.ok()) {
    gpio.fail(gpio.node(key)->source(),
              fmt::format("'gpio.{}' = \"{}\": {}", key, out, url.error().what));
  }
}

void read_gpio(TableReader& top, const std::string& path, GpioSection& out) {
  if (top.node("gpio") == nullptr) {
    top.known("gpio");
    return;
  }
  TableReader gpio(section(top, "gpio"), "gpio", path);
  out.configured = true;
  read_gpio_line(gpio, "estop", true, out.estop);
  read_gpio_line(gpio, "relay", true, out.relay);
  read_gpio_line(gpio, "beacon", false, out.beacon);
  read_gpio_line(gpio, "horn", false, out.horn);
  const bool sim = out.simulated();
  for (const char* key : {"relay", "beacon", "horn"}) {
    const toml::node* node = gpio.node(key);
    if (node == nullptr) continue;
    const std::string value = *node->value<std::string>();
    if ((value.rfind("sim:", 0) == 0) != sim) {
      gpio.fail(node->source(), fmt::format("'gpio.{}': the safety lines must be all simulated "
                                            "(sim:) or all real, like 'gpio.estop'",
                                            key));
    }
  }
  out.estop_closed_reads_low = read_choice(gpio, "estop_closed_reads", "high", {"high", "low"},
                                           "gpio.estop_closed_reads") == "low";
  gpio.read_in("estop_release_s", out.estop_release_s, 0.0, 2.0);
  out.relay_pulsed =
      read_choice(gpio, "relay_mode", "pulsed", {"pulsed", "level"}, "gpio.relay_mode") == "pulsed";
  gpio.read_positive("horn_s", out.horn_s, 10.0);
  gpio.reject_unknown();
}

void read_mast_sensor(TableReader& top, const std::string& path, MastSensorSection& out) {
  if (top.node("mast_sensor") == nullptr) {
    top.known("mast_sensor");
    return;
  }
  TableReader mast(section(top, "mast_sensor"), "mast_sensor", path);
  mast.require("url", out.url);
  if (out.url != "sim:mast" && out.url != "sim:mast-rtu") {
    if (auto url = hal::parse_modbus_url(out.url); !url.ok()) {
      mast.fail(mast.node("url")->source(),
                fmt::format("'mast_sensor.url' = \"{}\": {} (or \"sim:mast\", \"sim:mast-rtu\")",
                            out.url, url.error().what));
    }
  }
  mast_sensor::PollerConfig& p = out.poller;
  mast.read_positive("rate_hz", p.rate_hz, 200.0);
  mast.read_in("attempts", p.attempts, decltype(p.attempts){1}, decltype(p.attempts){10});
  mast.read_positive("stale_s", out.stale_s, 10.0);
  // The staleness watch must outlast one poll, or every reading is stale before the next.
  if (out.stale_s <= 1.0 / p.rate_hz) {
    const toml::node* n =
        mast.node("stale_s") != nullptr ? mast.node("stale_s") : mast.node("rate_hz");
    mast.fail(n->source(), fmt::format("'mast_sensor.stale_s' = {} is not longer than one poll "
                                       "({} s at 'mast_sensor.rate_hz' = {})",
                                       out.stale_s, 1.0 / p.rate_hz, p.rate_hz));
  }

  TableReader regs(section(mast, "registers"), "mast_sensor.registers", path);
  p.map.kind = read_choice(regs, "kind", "input", {"input", "holding"},
                           "mast_sensor.registers.kind") == "input"
                   ? mast_sensor::RegisterKind::kInput
                   : mast_sensor::RegisterKind::kHolding;
  regs.read_in("first", p.map.first, decltype(p.map.first){0}, decltype(p.map.first){65535});
  regs.read_in("count", p.map.count, decltype(p.map.count){1}, decltype(p.map.count){125});
  regs.read_in("lift_height", p.map.lift_height, decltype(p.map.lift_height){0},
               decltype(p.map.lift_height){124});
  regs.read_in("tilt", p.map.tilt, decltype(p.map.tilt){0}, decltype(p.map.tilt){124});
  regs.read_in("load_pressure", p.map.load_pressure, decltype(p.map.load_pressure){0},
               decltype(p.map.load_pressure){124});
  regs.read_in("status", p.map.status, decltype(p.map.status){0}, decltype(p.map.status){124});
  regs.read_positive("pressure_bar_per_count", p.map.pressure_bar_per_count, 100.0);
  regs.reject_unknown();

  TableReader cal(section(mast, "calibration"), "mast_sensor.calibration", path);
  cal.read_positive("piston_area_m2", p.calibration.piston_area_m2, 1.0);
  cal.read_in("tare_pressure_bar", p.calibration.tare_pressure_bar, 0.0, 500.0);
  cal.read_positive("force_ratio", p.calibration.force_ratio, 10.0);
  cal.reject_unknown();
  mast.reject_unknown();

  if (auto valid = mast_sensor::validate(p); !valid.ok()) {
    const toml::node* where = mast.node("registers");
    mast.fail(where != nullptr ? where->source() : mast.node("url")->source(),
              fmt::format("[mast_sensor]: {}", valid.error().what));
  }
}

const std::set<std::string> kLogLevels = {"trace", "debug",    "info", "warn",
                                          "error", "critical", "off"};

// A relative path in the file at `path` is taken from that file's folder.
std::string beside(const std::string& path, const std::string& value) {
  if (value.empty() || value.front() == '/') return value;
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? value : path.substr(0, slash + 1) + value;
}

}  // namespace

Config parse_config(const std::string& text, const std::string& path) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    throw ConfigError(path, e.source().begin.line, e.source().begin.column,
                      std::string(e.description()));
  }

  Config config;
  config.path = path;
  TableReader top(root, "", path);

  TableReader loop(section(top, "loop"), "loop", path);
  loop.read_in("rate_hz", config.loop.rate_hz, 10.0, 2000.0);
  loop.read_in("realtime_priority", config.loop.realtime_priority, 0, 99);
  loop.read("cpu_affinity", config.loop.cpu_affinity);
  loop.read("lock_memory", config.loop.lock_memory);
  loop.reject_unknown();

  TableReader log(section(top, "log"), "log", path);
  log.read("level", config.log.level);
  if (kLogLevels.count(config.log.level) == 0) {
    log.fail(log.node("level")->source(),
             fmt::format("'log.level' = \"{}\" is not one of trace, debug, info, warn, error, "
                         "critical, off",
                         config.log.level));
  }
  log.reject_unknown();

  TableReader server(section(top, "command_server"), "command_server", path);
  server.read("socket", config.command_server.socket);
  server.read("mode", config.command_server.mode);
  if ((config.command_server.mode & ~0660U) != 0) {
    server.fail(server.node("mode")->source(),
                fmt::format("'command_server.mode' = 0o{:o} gives more than 0o660 (read and write "
                            "for the daemon's user and the socket's group, nothing for others)",
                            config.command_server.mode));
  }
  server.read("operator_group", config.command_server.operator_group);
  server.read("read_only_group", config.command_server.read_only_group);
  server.reject_unknown();

  const toml::node* vehicle_node = root.get("vehicle");
  if (vehicle_node == nullptr) {
    throw ConfigError(path, 1, 1, "missing required table [vehicle]");
  }
  TableReader vehicle(section(top, "vehicle"), "vehicle", path);
  vehicle.require("can", config.vehicle.can);
  if (config.vehicle.can != "sim:truck" && config.vehicle.can.rfind("socketcan:", 0) != 0) {
    vehicle.fail(vehicle.node("can")->source(),
                 fmt::format("'vehicle.can' = \"{}\": expected \"sim:truck\" or "
                             "\"socketcan:IFACE\"",
                             config.vehicle.can));
  }
  if (config.vehicle.can == "socketcan:") {
    vehicle.fail(vehicle.node("can")->source(), "'vehicle.can' names no interface");
  }
  vehicle.read_in("wheelbase_m", config.vehicle.wheelbase_m, 0.5, 5.0);
  vehicle.read_in("heel_offset_m", config.vehicle.heel_offset_m, 0.0, 3.0);
  // Longer than the period of the report each watches (WheelReport 10 ms, SystemState 50 ms):
  // a shorter one would stop the truck between two good reports.
  vehicle.read_in("feedback_timeout_s", config.vehicle.feedback_timeout_s, 0.01, 1.0, true);
  vehicle.read_in("state_timeout_s", config.vehicle.state_timeout_s, 0.05, 2.0, true);
  vehicle.read_positive("max_speed_mps", config.vehicle.max_speed_mps, 3.0);
  vehicle.read_positive("max_steer_deg", config.vehicle.max_steer_deg, 90.0);
  vehicle.read_positive("max_lift_mps", config.vehicle.max_lift_mps, 1.0);
  vehicle.read_positive("max_tilt_deg", config.vehicle.max_tilt_deg, 15.0);
  vehicle.read_positive("stop_decel_mps2", config.vehicle.stop_decel_mps2, 5.0);
  vehicle.read_positive("shutdown_timeout_s", config.vehicle.shutdown_timeout_s, 60.0);
  vehicle.read_in("encoder_counts_per_m", config.vehicle.encoder_counts_per_m, 0.0, 1e6);
  vehicle.read("use_gyro", config.vehicle.use_gyro);
  vehicle.reject_unknown();

  TableReader sim(section(top, "sim_truck"), "sim_truck", path);
  sim.read("seed", config.sim_truck.seed);
  sim.read_in("rate_hz", config.sim_truck.rate_hz, 100.0, 2000.0);
  sim.reject_unknown();

  TableReader sim_world(section(top, "sim"), "sim", path);
  sim_world.read("scenario", config.sim.scenario);
  config.sim.scenario = beside(path, config.sim.scenario);
  sim_world.reject_unknown();

  TableReader lidar(section(top, "lidar"), "lidar", path);
  for (const char* name : {"tine", "left", "right"}) {
    if (lidar.node(name) == nullptr) {
      lidar.known(name);
      continue;
    }
    TableReader one(section(lidar, name), std::string("lidar.") + name, path);
    LidarSection l;
    l.name = name;
    one.require("url", l.url);
    const bool known_scheme = l.url.rfind("tcp://", 0) == 0 || l.url.rfind("serial://", 0) == 0 ||
                              l.url.rfind("usb://", 0) == 0 || l.url == std::string("sim:") + name;
    if (!known_scheme) {
      one.fail(one.node("url")->source(),
               fmt::format("'lidar.{}.url' = \"{}\": expected tcp://HOST:PORT, "
                           "serial:///dev/ttyACMn, usb://SERIAL or \"sim:{}\"",
                           name, l.url, name));
    }
    one.read("intensity", l.intensity);
    l.mount = default_mount(name);
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    double roll = l.mount.roll_rad / kDeg, pitch = l.mount.pitch_rad / kDeg,
           yaw = l.mount.yaw_rad / kDeg;
    one.read_in("mount_x_m", l.mount.x_m, -5.0, 5.0);
    one.read_in("mount_y_m", l.mount.y_m, -5.0, 5.0);
    one.read_in("mount_z_m", l.mount.z_m, -5.0, 5.0);
    one.read_in("mount_roll_deg", roll, -180.0, 180.0);
    one.read_in("mount_pitch_deg", pitch, -180.0, 180.0);
    one.read_in("mount_yaw_deg", yaw, -180.0, 180.0);
    l.mount.roll_rad = roll * kDeg;
    l.mount.pitch_rad = pitch * kDeg;
    l.mount.yaw_rad = yaw * kDeg;
    one.reject_unknown();
    config.lidars.push_back(l);
  }
  lidar.reject_unknown();

  read_gpio(top, path, config.gpio);
  read_mast_sensor(top, path, config.mast_sensor);

  TableReader record(section(top, "record"), "record", path);
  record.read("dir", config.record.dir);
  config.record.dir = beside(path, config.record.dir);
  record.read_in("segment_mb", config.record.segment_mb, 1.0, 4096.0);
  record.read_in("total_mb", config.record.total_mb, 1.0, 1048576.0);
  if (config.record.total_mb < config.record.segment_mb) {
    const toml::node* n =
        record.node("total_mb") != nullptr ? record.node("total_mb") : record.node("segment_mb");
    record.fail(
        n->source(),
        fmt::format("'record.total_mb' = {} is less than one segment ('record.segment_mb' = "
                    "{})",
                    config.record.total_mb, config.record.segment_mb));
  }
  record.reject_unknown();

  TableReader bench(section(top, "bench"), "bench", path);
  bench.read_positive("default_duration_s", config.bench.default_duration_s, 60.0);
  bench.read_positive("max_duration_s", config.bench.max_duration_s, 60.0);
  if (config.bench.default_duration_s > config.bench.max_duration_s) {
    const toml::node* n = bench.node("default_duration_s") != nullptr
                              ? bench.node("default_duration_s")
                              : bench.node("max_duration_s");
    bench.fail(n->source(),
               fmt::format("'bench.default_duration_s' = {} is longer than 'bench.max_duration_s' "
                           "= {}: every jog without --for would be refused",
                           config.bench.default_duration_s, config.bench.max_duration_s));
  }
  bench.reject_unknown();

  TableReader mission(section(top, "mission"), "mission", path);
  mission.read("controller", config.mission.controller);
  if (config.mission.controller != "steering-law" && config.mission.controller != "mpc") {
    mission.fail(mission.node("controller")->source(),
                 fmt::format("'mission.controller' = \"{}\": expected \"steering-law\" or \"mpc\"",
                             config.mission.controller));
  }
  mission.read_positive("travel_speed_mps", config.mission.travel_speed_mps, 3.0);
  mission.read_positive("approach_speed_mps", config.mission.approach_speed_mps, 3.0);
  mission.read_positive("insertion_speed_mps", config.mission.insertion_speed_mps, 3.0);
  // Slower as the tines near the pallet: insertion <= approach <= travel.
  const auto ordered = [&](const char* slow, double slow_v, const char* fast, double fast_v) {
    if (slow_v <= fast_v) return;
    const toml::node* n = mission.node(slow) != nullptr ? mission.node(slow) : mission.node(fast);
    mission.fail(n->source(), fmt::format("'mission.{}' = {} is faster than 'mission.{}' = {}",
                                          slow, slow_v, fast, fast_v));
  };
  ordered("insertion_speed_mps", config.mission.insertion_speed_mps, "approach_speed_mps",
          config.mission.approach_speed_mps);
  ordered("approach_speed_mps", config.mission.approach_speed_mps, "travel_speed_mps",
          config.mission.travel_speed_mps);
  mission.read_in("tine_length_m", config.mission.tine_length_m, 0.5, 3.0);
  mission.read_in("nominal_bed_height_m", config.mission.nominal_bed_height_m, 0.3, 2.0);
  mission.reject_unknown();

  top.reject_unknown();
  return config;
}

Config load_config(const std::string& path) {
  if (auto problem = hal::input_file_problem(path, "configuration file", kMaxConfigBytes)) {
    throw ConfigError(path, 1, 1, *problem);
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path, 1, 1, "cannot open the configuration file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_config(buffer.str(), path);
}

}  // namespace forklift::app
