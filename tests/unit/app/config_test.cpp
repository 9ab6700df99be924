#include "app/config.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <regex>
#include <sstream>

namespace forklift::app {
namespace {

constexpr const char* kMinimal = "[vehicle]\ncan = \"sim:truck\"\n";

// The message of the ConfigError parse_config throws for `text`, or "" when it parses.
std::string error_of(const std::string& text) {
  try {
    (void)parse_config(text, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, MinimalFileGetsDefaults) {
  const Config c = parse_config(kMinimal, "test.toml");
  EXPECT_EQ(c.vehicle.can, "sim:truck");
  EXPECT_DOUBLE_EQ(c.loop.rate_hz, 100.0);
  EXPECT_EQ(c.loop.realtime_priority, 0);
  EXPECT_FALSE(c.loop.lock_memory);
  EXPECT_EQ(c.command_server.socket, "auto");
  EXPECT_EQ(c.command_server.operator_group, "forkliftd");
  EXPECT_EQ(c.command_server.read_only_group, "");
  EXPECT_EQ(c.command_server.mode, 0660U);
  EXPECT_DOUBLE_EQ(c.vehicle.feedback_timeout_s, 0.02);  // two wheel-report periods
  EXPECT_DOUBLE_EQ(c.vehicle.state_timeout_s, 0.1);
}

TEST(Config, ReadsEveryField) {
  const Config c = parse_config(R"([loop]
rate_hz = 250.0
realtime_priority = 80
cpu_affinity = [1, 3]
lock_memory = true
[log]
level = "debug"
[command_server]
socket = "/tmp/x.sock"
mode = 0o600
operator_group = "drivers"
read_only_group = "viewers"
[vehicle]
can = "socketcan:can0"
wheelbase_m = 1.7
feedback_timeout_s = 0.2
[sim_truck]
seed = 42
rate_hz = 400
[bench]
default_duration_s = 2
max_duration_s = 10
)",
                                "t.toml");
  EXPECT_DOUBLE_EQ(c.loop.rate_hz, 250.0);
  EXPECT_EQ(c.loop.realtime_priority, 80);
  EXPECT_EQ(c.loop.cpu_affinity, (std::vector<int>{1, 3}));
  EXPECT_TRUE(c.loop.lock_memory);
  EXPECT_EQ(c.log.level, "debug");
  EXPECT_EQ(c.command_server.socket, "/tmp/x.sock");
  EXPECT_EQ(c.command_server.mode, 0600U);
  EXPECT_EQ(c.command_server.operator_group, "drivers");
  EXPECT_EQ(c.command_server.read_only_group, "viewers");
  EXPECT_EQ(c.vehicle.can, "socketcan:can0");
  EXPECT_DOUBLE_EQ(c.vehicle.wheelbase_m, 1.7);
  EXPECT_DOUBLE_EQ(c.vehicle.feedback_timeout_s, 0.2);
  EXPECT_EQ(c.sim_truck.seed, 42U);
  EXPECT_DOUBLE_EQ(c.sim_truck.rate_hz, 400.0);
  EXPECT_DOUBLE_EQ(c.bench.default_duration_s, 2.0);  // an integer is accepted for a number
  EXPECT_DOUBLE_EQ(c.bench.max_duration_s, 10.0);
}

TEST(Config, WrongTypeNamesFileLineColumn) {
  EXPECT_EQ(error_of("[loop]\nrate_hz = \"fast\"\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:11: error: 'loop.rate_hz' must be a number, not string");
  EXPECT_EQ(error_of("[vehicle]\ncan = 3\n"),
            "test.toml:2:7: error: 'vehicle.can' must be a string, not integer");
  EXPECT_EQ(error_of("[loop]\nlock_memory = 1\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:15: error: 'loop.lock_memory' must be a boolean, not integer");
  EXPECT_EQ(error_of("loop = 5\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:1:8: error: 'loop' must be a table");
}

TEST(Config, UnknownKeyNamesFileLineColumn) {
  EXPECT_EQ(error_of("[loop]\nrate_hz = 100\n  rate = 5\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:3:3: error: unknown key 'loop.rate'");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[lopo]\nrate_hz = 1\n"),
            "test.toml:3:2: error: unknown key 'lopo'");
}

TEST(Config, MissingRequiredKeyNamesTheTable) {
  EXPECT_EQ(error_of("[loop]\nrate_hz = 100\n\n[vehicle]\nwheelbase_m = 1.6\n"),
            "test.toml:4:1: error: missing required key 'vehicle.can'");
  EXPECT_EQ(error_of("[loop]\nrate_hz = 100\n"),
            "test.toml:1:1: error: missing required table [vehicle]");
}

TEST(Config, SyntaxErrorNamesFileLineColumn) {
  const std::string e = error_of("[vehicle]\ncan = \"sim:truck\nx = 1\n");
  EXPECT_EQ(e.rfind("test.toml:2:", 0), 0U) << e;
  EXPECT_NE(e.find(": error: "), std::string::npos) << e;
}

TEST(Config, ValuesOutOfRange) {
  EXPECT_EQ(error_of("[loop]\nrate_hz = 0\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:11: error: 'loop.rate_hz' = 0 must be in [10, 2000]");
  EXPECT_EQ(error_of("[loop]\nrealtime_priority = 120\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:21: error: 'loop.realtime_priority' = 120 must be in [0, 99]");
  EXPECT_EQ(error_of("[loop]\ncpu_affinity = [0, -1]\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:20: error: 'loop.cpu_affinity' must hold CPU numbers (0..4095)");
  EXPECT_EQ(error_of("[log]\nlevel = \"loud\"\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:9: error: 'log.level' = \"loud\" is not one of trace, debug, info, warn, "
            "error, critical, off");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"tcp://1.2.3.4\"\n"),
            "test.toml:2:7: error: 'vehicle.can' = \"tcp://1.2.3.4\": expected \"sim:truck\" or "
            "\"socketcan:IFACE\"");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nfeedback_timeout_s = -1.0\n"),
            "test.toml:3:22: error: 'vehicle.feedback_timeout_s' = -1 must be in (0.01, 1]");
  // Anyone who may open the socket may try to move the truck: others get nothing.
  EXPECT_EQ(error_of("[command_server]\nmode = 0o666\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:8: error: 'command_server.mode' = 0o666 gives more than 0o660 (read and "
            "write for the daemon's user and the socket's group, nothing for others)");
  EXPECT_EQ(error_of("[command_server]\nmode = 0o4660\n[vehicle]\ncan = \"sim:truck\"\n"),
            "test.toml:2:8: error: 'command_server.mode' = 0o4660 gives more than 0o660 (read and "
            "write for the daemon's user and the socket's group, nothing for others)");
}

TEST(Config, LidarsAndScenario) {
  const Config c = parse_config(R"([vehicle]
can = "sim:truck"
[sim]
scenario = "scenarios/x.toml"
[lidar.tine]
url = "tcp://192.168.0.10:10940"
intensity = true
[lidar.left]
url = "sim:left"
)",
                                "/etc/forkliftd/f.toml");
  ASSERT_EQ(c.lidars.size(), 2U);
  EXPECT_EQ(c.lidars[0].name, "tine");
  EXPECT_EQ(c.lidars[0].url, "tcp://192.168.0.10:10940");
  EXPECT_TRUE(c.lidars[0].intensity);
  EXPECT_EQ(c.lidars[1].name, "left");
  EXPECT_FALSE(c.lidars[1].intensity);
  EXPECT_EQ(c.sim.scenario, "/etc/forkliftd/scenarios/x.toml");  // relative to the file
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[lidar.top]\nurl = \"sim:top\"\n"),
            "test.toml:3:8: error: unknown key 'lidar.top'");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:left\"\n"),
            "test.toml:4:7: error: 'lidar.tine.url' = \"sim:left\": expected tcp://HOST:PORT, "
            "serial:///dev/ttyACMn, usb://SERIAL or \"sim:tine\"");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nintensity = true\n"),
            "test.toml:3:1: error: missing required key 'lidar.tine.url'");
}

TEST(Config, MissingFile) {
  try {
    (void)load_config("/nonexistent/forkliftd.toml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "/nonexistent/forkliftd.toml:1:1: error: cannot be read (No such file or "
                 "directory)");
  }
}

TEST(Config, SafetyGpioLines) {
  const Config none = parse_config(kMinimal, "test.toml");
  EXPECT_FALSE(none.gpio.configured);
  const Config c = parse_config(R"([vehicle]
can = "sim:truck"
[gpio]
estop = "gpiochip0:17?bias=pull-up"
estop_closed_reads = "low"
estop_release_s = 0.1
relay = "gpiochip0:22"
relay_mode = "level"
beacon = "gpiochip1:3"
horn_s = 1.5
)",
                                "test.toml");
  EXPECT_TRUE(c.gpio.configured);
  EXPECT_FALSE(c.gpio.simulated());
  EXPECT_EQ(c.gpio.estop, "gpiochip0:17?bias=pull-up");
  EXPECT_TRUE(c.gpio.estop_closed_reads_low);
  EXPECT_DOUBLE_EQ(c.gpio.estop_release_s, 0.1);
  EXPECT_FALSE(c.gpio.relay_pulsed);
  EXPECT_EQ(c.gpio.beacon, "gpiochip1:3");
  EXPECT_EQ(c.gpio.horn, "");
  EXPECT_DOUBLE_EQ(c.gpio.horn_s, 1.5);
  const Config sim = parse_config(
      "[vehicle]\ncan = \"sim:truck\"\n[gpio]\nestop = \"sim:estop\"\nrelay = \"sim:relay\"\n",
      "test.toml");
  EXPECT_TRUE(sim.gpio.simulated());
  EXPECT_TRUE(sim.gpio.relay_pulsed);  // the default: a crashed daemon drops the relay

  const std::string head = "[vehicle]\ncan = \"sim:truck\"\n[gpio]\n";
  EXPECT_EQ(error_of(head + "relay = \"sim:relay\"\n"),
            "test.toml:3:1: error: missing required key 'gpio.estop'");
  EXPECT_EQ(error_of(head + "estop = \"gpiochip0\"\nrelay = \"gpiochip0:2\"\n"),
            "test.toml:4:9: error: 'gpio.estop' = \"gpiochip0\": "
            "not a GPIO line: expected CHIP:OFFSET, e.g. gpiochip0:17");
  EXPECT_EQ(error_of(head + "estop = \"sim:estop\"\nrelay = \"gpiochip0:2\"\n"),
            "test.toml:5:9: error: 'gpio.relay': the safety lines must be all simulated (sim:) or "
            "all real, like 'gpio.estop'");
  EXPECT_EQ(error_of(head + "estop = \"sim:relay\"\nrelay = \"sim:relay\"\n"),
            "test.toml:4:9: error: 'gpio.estop' = \"sim:relay\": the simulated line is "
            "\"sim:estop\"");
  EXPECT_EQ(
      error_of(head + "estop = \"sim:estop\"\nrelay = \"sim:relay\"\nrelay_mode = \"blink\"\n"),
      "test.toml:6:14: error: 'gpio.relay_mode' = \"blink\" is not one of pulsed, level");
  EXPECT_EQ(error_of(head + "estop = \"sim:estop\"\nrelay = \"sim:relay\"\nestop_release_s = 5\n"),
            "test.toml:6:19: error: 'gpio.estop_release_s' = 5 must be in [0, 2]");
  EXPECT_EQ(error_of(head + "estop = \"sim:estop\"\nrelay = \"sim:relay\"\nsiren = \"x\"\n"),
            "test.toml:6:1: error: unknown key 'gpio.siren'");
}

TEST(Config, MastSensor) {
  EXPECT_TRUE(parse_config(kMinimal, "test.toml").mast_sensor.url.empty());
  const Config c = parse_config(R"([vehicle]
can = "sim:truck"
[mast_sensor]
url = "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3"
rate_hz = 50
attempts = 3
stale_s = 0.3
[mast_sensor.registers]
kind = "holding"
first = 100
count = 6
status = 5
pressure_bar_per_count = 0.05
[mast_sensor.calibration]
tare_pressure_bar = 12.5
)",
                                "test.toml");
  const mast_sensor::PollerConfig& p = c.mast_sensor.poller;
  EXPECT_EQ(c.mast_sensor.url, "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3");
  EXPECT_DOUBLE_EQ(p.rate_hz, 50.0);
  EXPECT_EQ(p.attempts, 3);
  EXPECT_DOUBLE_EQ(c.mast_sensor.stale_s, 0.3);
  EXPECT_EQ(p.map.kind, mast_sensor::RegisterKind::kHolding);
  EXPECT_EQ(p.map.first, 100U);
  EXPECT_EQ(p.map.count, 6U);
  EXPECT_EQ(p.map.status, 5U);
  EXPECT_EQ(p.map.tilt, 1U);  // default
  EXPECT_DOUBLE_EQ(p.map.pressure_bar_per_count, 0.05);
  EXPECT_DOUBLE_EQ(p.calibration.tare_pressure_bar, 12.5);

  const std::string head = "[vehicle]\ncan = \"sim:truck\"\n[mast_sensor]\n";
  EXPECT_EQ(parse_config(head + "url = \"sim:mast-rtu\"\n", "test.toml").mast_sensor.url,
            "sim:mast-rtu");
  const std::string e = error_of(head + "url = \"modbus-udp://x\"\n");
  EXPECT_EQ(e.rfind("test.toml:4:7: error: 'mast_sensor.url' = \"modbus-udp://x\": ", 0), 0U) << e;
  EXPECT_EQ(error_of(head + "url = \"sim:mast\"\n[mast_sensor.registers]\ncount = 2\nstatus = 3\n"),
            "test.toml:5:1: error: [mast_sensor]: mast sensor register offset outside the block");
  EXPECT_EQ(error_of(head + "url = \"sim:mast\"\nrate_hz = 0\n"),
            "test.toml:5:11: error: 'mast_sensor.rate_hz' = 0 must be in (0, 200]");
  EXPECT_EQ(error_of(head + "url = \"sim:mast\"\n[mast_sensor.registers]\nkind = \"coil\"\n"),
            "test.toml:6:8: error: 'mast_sensor.registers.kind' = \"coil\" is not one of input, "
            "holding");
  EXPECT_EQ(error_of(head + "rate_hz = 10\n"),
            "test.toml:3:1: error: missing required key 'mast_sensor.url'");
}

// Every configuration file the project ships must load.
// What switched a safety limit off or made it meaningless: infinity, absurd values, and keys
// that contradict each other.
TEST(Config, NonFiniteAndAbsurdLimitsAndBrokenRulesBetweenKeys) {
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nfeedback_timeout_s = inf\n"),
            "test.toml:3:22: error: 'vehicle.feedback_timeout_s' = inf must be in (0.01, 1]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nmax_speed_mps = inf\n"),
            "test.toml:3:17: error: 'vehicle.max_speed_mps' = inf must be in (0, 3]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nmax_speed_mps = 1000\n"),
            "test.toml:3:17: error: 'vehicle.max_speed_mps' = 1000 must be in (0, 3]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nstop_decel_mps2 = nan\n"),
            "test.toml:3:19: error: 'vehicle.stop_decel_mps2' = nan must be in (0, 5]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nfeedback_timeout_s = 0.005\n"),
            "test.toml:3:22: error: 'vehicle.feedback_timeout_s' = 0.005 must be in (0.01, 1]");
  EXPECT_EQ(error_of(std::string(kMinimal) + "[bench]\ndefault_duration_s = 40\n"),
            "test.toml:4:22: error: 'bench.default_duration_s' = 40 is longer than "
            "'bench.max_duration_s' = 30: every jog without --for would be refused");
  EXPECT_EQ(error_of(std::string(kMinimal) + "[bench]\nmax_duration_s = 0.5\n"),
            "test.toml:4:18: error: 'bench.default_duration_s' = 1 is longer than "
            "'bench.max_duration_s' = 0.5: every jog without --for would be refused");
  EXPECT_EQ(error_of(std::string(kMinimal) + "[mission]\ninsertion_speed_mps = 0.6\n"),
            "test.toml:4:23: error: 'mission.insertion_speed_mps' = 0.6 is faster than "
            "'mission.approach_speed_mps' = 0.5");
  EXPECT_EQ(error_of(std::string(kMinimal) + "[mission]\ntravel_speed_mps = 0.3\n"),
            "test.toml:4:20: error: 'mission.approach_speed_mps' = 0.5 is faster than "
            "'mission.travel_speed_mps' = 0.3");
  EXPECT_EQ(error_of(std::string(kMinimal) + "[mast_sensor]\nurl = \"sim:mast\"\nstale_s = 0.04\n"),
            "test.toml:5:11: error: 'mast_sensor.stale_s' = 0.04 is not longer than one poll "
            "(0.05 s at 'mast_sensor.rate_hz' = 20)");
}

TEST(Config, HugeValuesDirectoriesDevicesAndHugeFilesAreRefusedShortly) {
  const std::string huge(50 * 1024 * 1024, 'x');
  const std::string message = error_of("[vehicle]\ncan = \"" + huge + "\"\n");
  EXPECT_EQ(message,
            "test.toml:2:7: error: 'vehicle.can' is 52428800 characters long (at most 4096)");

  const std::string dir = "/tmp/forklift-config-test-" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0700);
  const auto load_error = [](const std::string& path) -> std::string {
    try {
      (void)load_config(path);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(load_error(dir), dir + ":1:1: error: is a directory, not a configuration file");
  EXPECT_EQ(load_error("/dev/null"), "/dev/null:1:1: error: is not a regular file");
  const std::string big = dir + "/big.toml";
  {
    std::ofstream out(big);
    out << kMinimal;
    for (int i = 0; i < 41000; ++i) out << "# padding padding padding\n";
  }
  EXPECT_EQ(load_error(big), big + ":1:1: error: is 1066028 bytes, more than 1 MiB");
  ::unlink(big.c_str());
  ::rmdir(dir.c_str());
}

// The README's configuration table states each numeric key's range; the loader must hold the
// same: the bounds accepted (or the open one refused), one past them refused with the range in
// the message, infinity refused.
TEST(Config, EveryRangeInTheReadmeIsTheLoaders) {
  std::ifstream in(std::string(FORKLIFT_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in);
  std::stringstream text;
  text << in.rdbuf();
  const std::string readme = text.str();
  const auto start = readme.find("## Configuration files");
  ASSERT_NE(start, std::string::npos);
  const std::string section = readme.substr(start, readme.find("\n## ", start + 1) - start);
  // A table name (`[vehicle]`) switches the table; a key with a range is checked in it.
  const std::regex token(
      R"(`\[([a-z_.]+)\]`|`([a-z_0-9]+)` \([^`]*?range ([\[(])(-?[0-9.]+), (-?[0-9.]+)\])");
  std::string table;
  int checked = 0;
  for (auto it = std::sregex_iterator(section.begin(), section.end(), token);
       it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    if (m[1].matched) {
      table = m[1];
      continue;
    }
    const std::string key = m[2];
    const bool open = m[3] == "(";
    const double lo = std::stod(m[4]);
    const double hi = std::stod(m[5]);
    const std::string name = table + "." + key;
    const auto config_with = [&](const std::string& value) {
      std::string t = "[vehicle]\ncan = \"sim:truck\"\n";
      const std::string line = key + " = " + value + "\n";
      if (table == "vehicle") return t + line;
      if (table.rfind("lidar.", 0) == 0)
        return t + "[" + table + "]\nurl = \"sim:" + table.substr(6) + "\"\n" + line;
      if (table == "gpio")
        return t + "[gpio]\nestop = \"sim:estop\"\nrelay = \"sim:relay\"\n" + line;
      if (table == "mast_sensor") return t + "[mast_sensor]\nurl = \"sim:mast\"\n" + line;
      if (table.rfind("mast_sensor.", 0) == 0) {
        return t + "[mast_sensor]\nurl = \"sim:mast\"\n[" + table + "]\n" + line;
      }
      return t + "[" + table + "]\n" + line;
    };
    const std::string range_error =
        fmt::format("'{}' = {} must be in {}{}, {}]", name, hi + 1, open ? '(' : '[', lo, hi);
    const auto range_refused = [&](double v) {
      return error_of(config_with(fmt::format("{}", v)))
                 .find(fmt::format("'{}' = {} must be in", name, v)) != std::string::npos;
    };
    EXPECT_FALSE(range_refused(hi))
        << name << " = " << hi << ": " << error_of(config_with(fmt::format("{}", hi)));
    EXPECT_EQ(range_refused(lo), open) << name << " = " << lo;
    EXPECT_TRUE(range_refused(lo - 1)) << name << " = " << lo - 1;
    EXPECT_NE(error_of(config_with(fmt::format("{}", hi + 1))).find(range_error), std::string::npos)
        << name << ": " << error_of(config_with(fmt::format("{}", hi + 1)));
    EXPECT_NE(error_of(config_with("inf")).find("'" + name + "'"), std::string::npos) << name;
    ++checked;
  }
  EXPECT_GE(checked, 40);  // every numeric key of the table, not a few the pattern happened on
}

TEST(Config, ShippedFilesLoad) {
  const std::string source = FORKLIFT_SOURCE_DIR;
  for (const char* name : {"sim.toml", "bench.toml", "forkliftd.toml"}) {
    const std::string path = source + "/config/" + name;
    EXPECT_NO_THROW((void)load_config(path)) << path;
  }
}

}  // namespace
}  // namespace forklift::app

namespace forklift::app {
namespace {

TEST(Config, MissionAndMounts) {
  const Config c = parse_config(R"([vehicle]
can = "sim:truck"
encoder_counts_per_m = 0
use_gyro = false
[lidar.tine]
url = "sim:tine"
mount_y_m = 0.27
mount_yaw_deg = 0.3
[lidar.left]
url = "sim:left"
[mission]
controller = "mpc"
approach_speed_mps = 0.4
nominal_bed_height_m = 1.3
)",
                                "test.toml");
  EXPECT_DOUBLE_EQ(c.vehicle.encoder_counts_per_m, 0.0);
  EXPECT_FALSE(c.vehicle.use_gyro);
  ASSERT_EQ(c.lidars.size(), 2U);
  EXPECT_DOUBLE_EQ(c.lidars[0].mount.y_m, 0.27);
  EXPECT_NEAR(c.lidars[0].mount.yaw_rad, 0.3 * M_PI / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(c.lidars[0].mount.x_m, 1.10);  // the rest of the default mount
  EXPECT_DOUBLE_EQ(c.lidars[1].mount.y_m, 0.70);
  EXPECT_NEAR(c.lidars[1].mount.roll_rad, M_PI / 2.0, 1e-15);
  EXPECT_EQ(c.mission.controller, "mpc");
  EXPECT_DOUBLE_EQ(c.mission.approach_speed_mps, 0.4);
  EXPECT_DOUBLE_EQ(c.mission.nominal_bed_height_m, 1.3);
  EXPECT_DOUBLE_EQ(c.mission.insertion_speed_mps, 0.2);  // default
}

TEST(Config, MissionErrorsNameFileLineColumn) {
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[mission]\ncontroller = \"pid\"\n"),
            "test.toml:4:14: error: 'mission.controller' = \"pid\": expected \"steering-law\" or "
            "\"mpc\"");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[mission]\ninsertion_speed_mps = 0\n"),
            "test.toml:4:23: error: 'mission.insertion_speed_mps' = 0 must be in (0, 3]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\nencoder_counts_per_m = -1\n"),
            "test.toml:3:24: error: 'vehicle.encoder_counts_per_m' = -1 must be in [0, 1000000]");
  EXPECT_EQ(error_of("[vehicle]\ncan = \"sim:truck\"\n[mission]\nspeed = 1\n"),
            "test.toml:4:1: error: unknown key 'mission.speed'");
}

}  // namespace
}  // namespace forklift::app
