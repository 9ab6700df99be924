#include "app/config.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <fstream>
#include <set>
#include <sstream>

#include "hal/linux/gpiod_lines.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"

namespace forklift::app {

ConfigError::ConfigError(std::string file, std::uint32_t line, std::uint32_t column,
                         const std::string& message)
    : std::runtime_error(fmt::format("{}:{}:{}: error: {}", file, line, column, message)),
      file_(std::move(file)),
      line_(line),
      column_(column) {}

geometry::Mount default_mount(std::string_view name) {
  if (name == "left") return {0.0, 0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
  if (name == "right") return {0.0, -0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
  return {1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
}

namespace {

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

  // Positive, finite values (rates, timeouts, limits).
  void read_positive(const char* key, double& out) {
    read(key, out);
    if (const toml::node* node = table_.get(key); node != nullptr && !(out > 0.0)) {
      fail(node->source(), fmt::format("'{}' must be > 0", qualified(key)));
    }
  }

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
      if (auto v = node.value_exact<std::string>()) return *v;
      type_error(node, key, "a string");
    } else if constexpr (std::is_same_v<T, double>) {
      if (node.is_floating_point() || node.is_integer()) return *node.value<double>();
      type_error(node, key, "a number");
    } else if constexpr (std::is_integral_v<T>) {
      auto v = node.value_exact<std::int64_t>();
      if (!v) type_error(node, key, "an integer");
      if (*v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
          static_cast<std::uint64_t>(*v) > std::numeric_limits<T>::max()) {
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
  gpio.read("estop_release_s", out.estop_release_s);
  if (const toml::node* n = gpio.node("estop_release_s");
      n != nullptr && !(out.estop_release_s >= 0.0 && out.estop_release_s <= 2.0)) {
    gpio.fail(n->source(), "'gpio.estop_release_s' must be in [0, 2] s");
  }
  out.relay_pulsed =
      read_choice(gpio, "relay_mode", "pulsed", {"pulsed", "level"}, "gpio.relay_mode") == "pulsed";
  gpio.read_positive("horn_s", out.horn_s);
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
  mast.read_positive("rate_hz", p.rate_hz);
  mast.read("attempts", p.attempts);
  mast.read_positive("stale_s", out.stale_s);

  TableReader regs(section(mast, "registers"), "mast_sensor.registers", path);
  p.map.kind = read_choice(regs, "kind", "input", {"input", "holding"},
                           "mast_sensor.registers.kind") == "input"
                   ? mast_sensor::RegisterKind::kInput
                   : mast_sensor::RegisterKind::kHolding;
  regs.read("first", p.map.first);
  regs.read("count", p.map.count);
  regs.read("lift_height", p.map.lift_height);
  regs.read("tilt", p.map.tilt);
  regs.read("load_pressure", p.map.load_pressure);
  regs.read("status", p.map.status);
  regs.read_positive("pressure_bar_per_count", p.map.pressure_bar_per_count);
  regs.reject_unknown();

  TableReader cal(section(mast, "calibration"), "mast_sensor.calibration", path);
  cal.read_positive("piston_area_m2", p.calibration.piston_area_m2);
  cal.read("tare_pressure_bar", p.calibration.tare_pressure_bar);
  cal.read_positive("force_ratio", p.calibration.force_ratio);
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
  loop.read_positive("rate_hz", config.loop.rate_hz);
  if (config.loop.rate_hz > 10000.0) {
    loop.fail(loop.node("rate_hz")->source(), "'loop.rate_hz' must be <= 10000");
  }
  loop.read("realtime_priority", config.loop.realtime_priority);
  if (config.loop.realtime_priority < 0 || config.loop.realtime_priority > 99) {
    loop.fail(loop.node("realtime_priority")->source(), "'loop.realtime_priority' must be 0..99");
  }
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
  vehicle.read_positive("wheelbase_m", config.vehicle.wheelbase_m);
  vehicle.read("heel_offset_m", config.vehicle.heel_offset_m);
  vehicle.read_positive("feedback_timeout_s", config.vehicle.feedback_timeout_s);
  vehicle.read_positive("state_timeout_s", config.vehicle.state_timeout_s);
  vehicle.read_positive("max_speed_mps", config.vehicle.max_speed_mps);
  vehicle.read_positive("max_steer_deg", config.vehicle.max_steer_deg);
  vehicle.read_positive("max_lift_mps", config.vehicle.max_lift_mps);
  vehicle.read_positive("max_tilt_deg", config.vehicle.max_tilt_deg);
  vehicle.read_positive("stop_decel_mps2", config.vehicle.stop_decel_mps2);
  vehicle.read_positive("shutdown_timeout_s", config.vehicle.shutdown_timeout_s);
  vehicle.read("encoder_counts_per_m", config.vehicle.encoder_counts_per_m);
  if (config.vehicle.encoder_counts_per_m < 0.0) {
    vehicle.fail(vehicle.node("encoder_counts_per_m")->source(),
                 "'vehicle.encoder_counts_per_m' must be >= 0 (0: odometry from the speed)");
  }
  vehicle.read("use_gyro", config.vehicle.use_gyro);
  vehicle.reject_unknown();

  TableReader sim(section(top, "sim_truck"), "sim_truck", path);
  sim.read("seed", config.sim_truck.seed);
  sim.read_positive("rate_hz", config.sim_truck.rate_hz);
  sim.reject_unknown();

  TableReader sim_world(section(top, "sim"), "sim", path);
  sim_world.read("scenario", config.sim.scenario);
  if (!config.sim.scenario.empty() && config.sim.scenario.front() != '/') {
    const auto slash = path.find_last_of('/');
    if (slash != std::string::npos)
      config.sim.scenario = path.substr(0, slash + 1) + config.sim.scenario;
  }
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
    one.read("mount_x_m", l.mount.x_m);
    one.read("mount_y_m", l.mount.y_m);
    one.read("mount_z_m", l.mount.z_m);
    one.read("mount_roll_deg", roll);
    one.read("mount_pitch_deg", pitch);
    one.read("mount_yaw_deg", yaw);
    l.mount.roll_rad = roll * kDeg;
    l.mount.pitch_rad = pitch * kDeg;
    l.mount.yaw_rad = yaw * kDeg;
    one.reject_unknown();
    config.lidars.push_back(l);
  }
  lidar.reject_unknown();

  read_gpio(top, path, config.gpio);
  read_mast_sensor(top, path, config.mast_sensor);

  TableReader bench(section(top, "bench"), "bench", path);
  bench.read_positive("default_duration_s", config.bench.default_duration_s);
  bench.read_positive("max_duration_s", config.bench.max_duration_s);
  bench.reject_unknown();

  TableReader mission(section(top, "mission"), "mission", path);
  mission.read("controller", config.mission.controller);
  if (config.mission.controller != "steering-law" && config.mission.controller != "mpc") {
    mission.fail(mission.node("controller")->source(),
                 fmt::format("'mission.controller' = \"{}\": expected \"steering-law\" or \"mpc\"",
                             config.mission.controller));
  }
  mission.read_positive("travel_speed_mps", config.mission.travel_speed_mps);
  mission.read_positive("approach_speed_mps", config.mission.approach_speed_mps);
  mission.read_positive("insertion_speed_mps", config.mission.insertion_speed_mps);
  mission.read_positive("tine_length_m", config.mission.tine_length_m);
  mission.read_positive("nominal_bed_height_m", config.mission.nominal_bed_height_m);
  mission.reject_unknown();

  top.reject_unknown();
  return config;
}

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, 1, 1, "cannot open the configuration file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_config(buffer.str(), path);
}

}  // namespace forklift::app
