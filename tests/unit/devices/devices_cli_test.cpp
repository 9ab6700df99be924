// forkliftctl modbus read / gpio show, run as a separate process: against the simulated mast
// sensor over TCP loopback and over a pty, and against a GPIO chip that does not exist.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sim/sim_mast_sensor.hpp"

extern char** environ;

namespace forklift {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

CliRun forkliftctl(const std::vector<std::string>& args) {
  static int serial = 0;
  const fs::path dir = fs::temp_directory_path() / ("devices_cli_" + std::to_string(::getpid()) +
                                                    "_" + std::to_string(serial++));
  fs::create_directories(dir);
  std::vector<std::string> words{FORKLIFTCTL_PATH};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const std::string out = (dir / "out").string();
  const std::string err = (dir / "err").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  CliRun run;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) == 0) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  posix_spawn_file_actions_destroy(&actions);
  run.out = read_all(out);
  run.err = read_all(err);
  fs::remove_all(dir);
  return run;
}

mast_sensor::MastValues sample_values() {
  // 1.234 m, -2.50 deg, 956 kg -> 52.3 bar with the default calibration, status 0x000f.
  return {1.234, -2.5 * 3.14159265358979323846 / 180.0, 956.0, mast_sensor::kStatusAllGood};
}

TEST(DevicesCli, ModbusReadOverTcp) {
  auto server = sim::SimMastSensorServer::listen_tcp(sim::SimMastSensorConfig{}, sample_values,
                                                     "127.0.0.1", 0);
  ASSERT_TRUE(server.ok());
  const CliRun r = forkliftctl({"modbus", "read", "--url",
                                "modbus-tcp://127.0.0.1:" + std::to_string((*server)->port()),
                                "--register", "0", "--count", "4", "--input"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "    0   1234  0x04d2    1234\n"
            "    1  65286  0xff06    -250\n"
            "    2    523  0x020b     523\n"
            "    3     15  0x000f      15\n");
}

TEST(DevicesCli, ModbusReadOverRtuPtyAndErrors) {
  sim::SimMastSensorConfig config;
  config.unit = 3;
  auto server = sim::SimMastSensorServer::open_rtu_pty(config, sample_values);
  ASSERT_TRUE(server.ok());
  const std::string url = "modbus-rtu://" + (*server)->pty_path() + "?slave=3&timeout_ms=200";
  const CliRun holding = forkliftctl({"modbus", "read", "--url", url, "--register", "3"});
  EXPECT_EQ(holding.exit_code, 0) << holding.err;
  EXPECT_EQ(holding.out, "    3     15  0x000f      15\n");

  const CliRun outside =
      forkliftctl({"modbus", "read", "--url", url, "--register", "8", "--input"});
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_EQ(outside.err,
            "forkliftctl: error: reading input registers 8..8: illegal data address\n");

  ASSERT_TRUE((*server)->set_fault(sim::MastSensorFault::kCorruptCrc).ok());
  const CliRun crc = forkliftctl({"modbus", "read", "--url", url, "--register", "0"});
  EXPECT_EQ(crc.exit_code, 1);
  EXPECT_EQ(crc.err,
            "forkliftctl: error: reading holding registers 0..0: Modbus response with a bad CRC\n");
}

TEST(DevicesCli, ModbusBadArguments) {
  const CliRun bad_url =
      forkliftctl({"modbus", "read", "--url", "modbus-udp://x", "--register", "0"});
  EXPECT_EQ(bad_url.exit_code, 2);
  EXPECT_EQ(bad_url.err,
            "forkliftctl: error: modbus-udp://x: unknown Modbus scheme: expected modbus-rtu:// or "
            "modbus-tcp://\n");
  const CliRun past = forkliftctl(
      {"modbus", "read", "--url", "modbus-tcp://h", "--register", "65535", "--count", "2"});
  EXPECT_EQ(past.exit_code, 2);
  const CliRun count = forkliftctl(
      {"modbus", "read", "--url", "modbus-tcp://h", "--register", "0", "--count", "126"});
  EXPECT_EQ(count.exit_code, 2);
}

TEST(DevicesCli, GpioShowReportsMissingChipAndBadUrls) {
  const CliRun missing =
      forkliftctl({"gpio", "show", "--url", "no-such-gpiochip-cli:4?bias=pull-up"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(missing.out, "no-such-gpiochip-cli:4?bias=pull-up  error: no such GPIO chip\n");
  const CliRun bad = forkliftctl({"gpio", "show", "--url", "gpiochip0"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(bad.err,
            "forkliftctl: error: gpiochip0: not a GPIO line: expected CHIP:OFFSET, e.g. "
            "gpiochip0:17\n");
  const CliRun set =
      forkliftctl({"gpio", "set", "--url", "no-such-gpiochip-cli:1", "--value", "1"});
  EXPECT_EQ(set.exit_code, 1);
  EXPECT_EQ(set.err, "forkliftctl: error: no-such-gpiochip-cli:1: no such GPIO chip\n");
}

// `forkliftctl sim mast-sensor` in the background: the URL it prints is what `modbus read` uses.
TEST(DevicesCli, SimMastSensorServesWhatModbusReadPrints) {
  for (const bool rtu : {false, true}) {
    std::array<int, 2> out{-1, -1};
    ASSERT_EQ(::pipe(out.data()), 0);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    std::vector<std::string> words{
        FORKLIFTCTL_PATH, "sim", "mast-sensor", "--height", "2.5", "--tilt-deg", "1.5",
        "--unit",         "7",   "--seconds",   "20"};
    if (rtu) {
      words.emplace_back("--rtu-pty");
    } else {
      words.emplace_back("--listen");
      words.emplace_back("127.0.0.1:0");
    }
    std::vector<char*> argv;
    for (std::string& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    pid_t pid = -1;
    ASSERT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    std::string line;
    while (line.find('\n') == std::string::npos) {
      pollfd p{out[0], POLLIN, 0};
      if (::poll(&p, 1, 10000) <= 0) break;
      std::array<char, 256> buf{};
      const ssize_t n = ::read(out[0], buf.data(), buf.size());
      if (n <= 0) break;
      line.append(buf.data(), static_cast<std::size_t>(n));
    }
    ::close(out[0]);
    ASSERT_NE(line.find('\n'), std::string::npos) << "no URL printed";
    const std::string url = line.substr(0, line.find('\n'));
    EXPECT_EQ(url.rfind(rtu ? "modbus-rtu:///dev/pts/" : "modbus-tcp://127.0.0.1:", 0), 0u) << url;
    EXPECT_NE(url.find(rtu ? "?slave=7" : "?unit=7"), std::string::npos) << url;
    const CliRun read =
        forkliftctl({"modbus", "read", "--url", url, "--register", "0", "--count", "2", "--input"});
    EXPECT_EQ(read.exit_code, 0) << read.err;
    EXPECT_EQ(read.out,
              "    0   2500  0x09c4    2500\n"
              "    1    150  0x0096     150\n");
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
}

}  // namespace
}  // namespace forklift
