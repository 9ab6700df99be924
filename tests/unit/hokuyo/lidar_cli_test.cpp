// forkliftctl lidar info / scan, run as a separate process against the scripted device over a
// real TCP loopback socket and over a pty.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "device_thread.hpp"
#include "hal/linux/pty_pair.hpp"
#include "hal/linux/tcp_stream.hpp"

extern char** environ;

namespace forklift::hokuyo {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct TempDir {
  fs::path path = fs::temp_directory_path() /
                  ("hokuyo_cli_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
  inline static int n = 0;
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

Outcome forkliftctl(const std::vector<std::string>& args, const TempDir& dir) {
  std::vector<std::string> argv_s = {FORKLIFTCTL_PATH};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out = (dir.path / "stdout").string();
  const std::string err = (dir.path / "stderr").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  Outcome run;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) == 0) {
    int status = 0;
    waitpid(pid, &status, 0);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  posix_spawn_file_actions_destroy(&actions);
  run.out = slurp(out);
  run.err = slurp(err);
  return run;
}

struct TcpDevice {
  testing::DeviceThread thread;
  std::string url;
  explicit TcpDevice(testing::DeviceOptions options = {}) : thread(std::move(options)) {
    auto listener = hal::TcpListener::listen("127.0.0.1", 0);
    EXPECT_TRUE(listener.ok());
    url = "tcp://127.0.0.1:" + std::to_string(listener->port());
    thread.serve_tcp(std::move(listener).value());
  }
};

TEST(LidarCli, InfoOverTcp) {
  TcpDevice device;
  TempDir dir;
  const Outcome r = forkliftctl({"lidar", "info", "--url", device.url}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("vendor:   Hokuyo Automatic Co.,Ltd.\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("product:  SOKUIKI Sensor TOP-URG UTM-30LX-EW\n"), std::string::npos);
  EXPECT_NE(r.out.find("firmware: 1.2.3(01/Jan./2020)\n"), std::string::npos);
  EXPECT_NE(r.out.find("serial:   H1234567\n"), std::string::npos);
  EXPECT_NE(r.out.find("protocol: SCIP 2.0\n"), std::string::npos);
  EXPECT_NE(r.out.find("  MODL: UTM-30LX-EW\n"), std::string::npos);
  EXPECT_NE(r.out.find("  DMIN: 23\n"), std::string::npos);
  EXPECT_NE(r.out.find("  SCAN: 2400\n"), std::string::npos);
  EXPECT_NE(r.out.find("  LASR: ON\n"), std::string::npos);
}

TEST(LidarCli, InfoJsonOverPty) {
  auto pty = hal::PtyPair::open();
  ASSERT_TRUE(pty.ok());
  testing::DeviceThread device;
  device.serve(pty->take_master());
  TempDir dir;
  const Outcome r =
      forkliftctl({"lidar", "info", "--json", "--url", "serial://" + pty->slave_path()}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["serial"], "H1234567");
  EXPECT_EQ(j["parameters"]["AMAX"], "1080");
  EXPECT_EQ(j["parameters"]["ARES"], "1440");
  EXPECT_EQ(j["status"]["SCSP"], "2400");
}

TEST(LidarCli, ScanWritesJsonLinesAndSvg) {
  TcpDevice device;
  TempDir dir;
  const std::string jsonl = (dir.path / "scans.jsonl").string();
  const std::string svg = (dir.path / "scan.svg").string();
  const Outcome r = forkliftctl({"lidar", "scan", "--url", device.url, "--count", "5", "--out",
                                 jsonl, "--svg", svg, "--frame", "tine"},
                                dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("5 scans of 1081 ranges"), std::string::npos) << r.out;
  std::ifstream in(jsonl);
  std::string line;
  std::vector<nlohmann::json> scans;
  while (std::getline(in, line)) scans.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(scans.size(), 5U);
  std::size_t valid_last = 0;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const auto& s = scans[k];
    EXPECT_EQ(s["frame"], "tine");
    EXPECT_NEAR(s["angle_min"].get<double>(), -2.356194, 1e-6);
    EXPECT_NEAR(s["angle_increment"].get<double>(), 0.004363323, 1e-9);
    EXPECT_DOUBLE_EQ(s["range_min"].get<double>(), 0.023);
    EXPECT_DOUBLE_EQ(s["range_max"].get<double>(), 60.0);
    ASSERT_EQ(s["ranges"].size(), 1081U);
    EXPECT_TRUE(s["ranges"][5].is_null());  // the device reports "no object" at step 5
    // Device values: 500 + (37 i + 11 scan) mod 29000 mm, so neighbours differ by 37 mm.
    EXPECT_NEAR(s["ranges"][2].get<double>() - s["ranges"][1].get<double>(), 0.037, 1e-9);
    EXPECT_FALSE(s.contains("intensities"));
    if (k > 0) {
      // 25 ms apart on the sensor's timeline (device timer at 1 ms resolution).
      EXPECT_NEAR(s["stamp"].get<double>() - scans[k - 1]["stamp"].get<double>(), 0.025, 0.0015);
    }
    valid_last = 0;
    for (const auto& v : s["ranges"]) valid_last += v.is_null() ? 0 : 1;
  }
  const std::string drawing = slurp(svg);
  EXPECT_EQ(drawing.rfind("<svg", 0), 0U);
  std::size_t points = 0;
  for (std::size_t p = drawing.find("r=\"1.5\""); p != std::string::npos;
       p = drawing.find("r=\"1.5\"", p + 1)) {
    ++points;
  }
  EXPECT_EQ(points, valid_last);
  EXPECT_NE(drawing.find("<g id=\"rings\""), std::string::npos);
  EXPECT_NE(drawing.find("<g id=\"sensor\""), std::string::npos);
}

TEST(LidarCli, ScanWithIntensityOverPty) {
  auto pty = hal::PtyPair::open();
  ASSERT_TRUE(pty.ok());
  testing::DeviceThread device;
  device.serve(pty->take_master());
  TempDir dir;
  const std::string jsonl = (dir.path / "scans.jsonl").string();
  const Outcome r = forkliftctl({"lidar", "scan", "--url", "serial://" + pty->slave_path(),
                                 "--count", "3", "--intensity", "--out", jsonl},
                                dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(jsonl);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    const auto s = nlohmann::json::parse(line);
    ASSERT_EQ(s["intensities"].size(), 1081U);
    ++n;
  }
  EXPECT_EQ(n, 3);
}

TEST(LidarCli, BadUrlIsExitTwoAndUnreachableIsExitOne) {
  TempDir dir;
  const Outcome bad = forkliftctl({"lidar", "info", "--url", "tcp://host:99999"}, dir);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bad lidar URL 'tcp://host:99999': port must be a number from 1 to 65535"),
            std::string::npos)
      << bad.err;
  auto listener = hal::TcpListener::listen("127.0.0.1", 0);
  ASSERT_TRUE(listener.ok());
  const std::string url = "tcp://127.0.0.1:" + std::to_string(listener->port());
  { auto closed = std::move(listener); }
  const Outcome down = forkliftctl({"lidar", "scan", "--url", url, "--timeout", "0.5"}, dir);
  EXPECT_EQ(down.exit_code, 1);
  EXPECT_NE(down.err.find("got 0 of 1 scans: no answer from the sensor (state disconnected, "
                          "connecting failed: i/o error"),
            std::string::npos)
      << down.err;
}

}  // namespace
}  // namespace forklift::hokuyo
