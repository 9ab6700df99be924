// forkliftd and forkliftctl as processes, the way a user runs them: exit codes, the statistics
// file, configuration errors, and bench commands moving the simulated truck of sim.toml.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "app/command_server.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct ProcessResult {
  int exit_code;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class DaemonProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("forkliftd-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    socket_ = (dir_ / "ctl.sock").string();
  }
  void TearDown() override {
    if (daemon_pid_ > 0) {
      ::kill(daemon_pid_, SIGKILL);
      ::waitpid(daemon_pid_, nullptr, 0);
    }
    fs::remove_all(dir_);
  }

  // sim.toml with this test's own socket, and the daemon's feedback timeouts relaxed to 0.5 s:
  // these tests check the command path through real processes on a shared machine, where a
  // 50 ms scheduling gap would latch the supervisor; its time bounds are tested on virtual time
  // (tests/unit/safety, lockstep_test.cpp). Run as root (CI), the loop thread gets SCHED_FIFO as
  // on the truck: builds beside the test then cannot starve it into overruns (a latch) or make
  // the simulated truck's 100 ms command timeout trip on frames the loop did not send.
  fs::path sim_config() {
    std::string text = slurp(fs::path(FORKLIFT_SOURCE_DIR) / "config" / "sim.toml");
    const std::vector<std::pair<std::string, std::string>> keys = {
        {"feedback_timeout_s = ", "0.5"},
        {"state_timeout_s = ", "0.5"},
        {"realtime_priority = ", ::geteuid() == 0 ? "20" : "0"}};
    for (const auto& [key, value] : keys) {
      const std::size_t at = text.find("\n" + key);
      const std::size_t end = text.find('\n', at + 1);
      text.replace(at + 1, end - at - 1, key + value);
    }
    const std::string from = "socket = \"auto\"";
    text.replace(text.find(from), from.size(), "socket = \"" + socket_ + "\"");
    const std::string scenario = "scenario = \"scenarios/";
    text.replace(text.find(scenario), scenario.size(),
                 "scenario = \"" + std::string(FORKLIFT_SOURCE_DIR) + "/config/scenarios/");
    const fs::path path = dir_ / "sim.toml";
    std::ofstream(path) << text;
    return path;
  }

  ProcessResult run(const std::string& command) {
    const fs::path out = dir_ / "out.txt";
    const fs::path err = dir_ / "err.txt";
    const int status =
        std::system((command + " > " + out.string() + " 2> " + err.string()).c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
  }

  ProcessResult ctl(const std::string& args) {
    return run(std::string(FORKLIFTCTL_BIN) + " --socket " + socket_ + " " + args);
  }

  void start_daemon(const fs::path& config, const std::string& run_for,
                    const std::vector<std::pair<std::string, std::string>>& env = {}) {
    daemon_pid_ = ::fork();
    ASSERT_GE(daemon_pid_, 0);
    if (daemon_pid_ == 0) {
      for (const auto& [name, value] : env) ::setenv(name.c_str(), value.c_str(), 1);
      const std::string log = (dir_ / "daemon.log").string();
      std::freopen(log.c_str(), "w", stderr);
      std::freopen((dir_ / "daemon.out").string().c_str(), "w", stdout);
      ::execl(FORKLIFTD_BIN, FORKLIFTD_BIN, "--config", config.c_str(), "--run-for",
              run_for.c_str(), "--stats-json", (dir_ / "stats.json").c_str(),
              static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    for (int i = 0; i < 200 && !fs::exists(socket_); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    ASSERT_TRUE(fs::exists(socket_)) << slurp(dir_ / "daemon.log");
  }

  int wait_daemon() {
    sample_runqueue_waits();
    int status = 0;
    ::waitpid(daemon_pid_, &status, 0);
    daemon_pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  json status() {
    sample_runqueue_waits();
    const json reply = forklift::app::send_request(socket_, {{"cmd", "status"}});
    EXPECT_EQ(reply["ok"], true);
    return reply["status"];
  }

  // Polls the status until `pred` holds or `timeout_s` passes; returns the last status.
  template <typename Pred>
  json wait_for(Pred pred, double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json s = status();
    while (!pred(s) && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      s = status();
    }
    return s;
  }

  // After a reset: the supervisor normal and the truck engaged again (or the last status).
  json wait_engaged() {
    return wait_for(
        [](const json& s) {
          return s["safety"]["state"] == "normal" && s["vehicle"]["mode"] == "ACTIVE";
        },
        3.0);
  }

  // How long each of the daemon's threads has waited runnable but not running since it started,
  // from the scheduler's own accounting (/proc/PID/task/TID/schedstat, second field, ns). A
  // thread that waited less than the shortest deadline here cannot have missed it for want of
  // CPU, whatever the machine was doing.
  void sample_runqueue_waits() {
    if (daemon_pid_ <= 0) return;
    std::error_code ec;
    const fs::path tasks = fs::path("/proc") / std::to_string(daemon_pid_) / "task";
    for (const auto& task : fs::directory_iterator(tasks, ec)) {
      std::ifstream in(task.path() / "schedstat");
      double run_ns = 0.0;
      double wait_ns = 0.0;
      if (in >> run_ns >> wait_ns) {
        const double waited = wait_ns * 1e-9;
        most_waited_s_ = std::max(most_waited_s_, waited);
      }
    }
  }

  // Runs `scenario` (it starts the daemon) and, when it failed while one of the daemon's threads
  // had waited for the CPU at least kStarvedS in all, up to twice more from a fresh daemon: these
  // tests check the command path on wall-clock time, and a starved process misses deadlines
  // however right it is. A failure without that proof is reported as it happened; so is the third
  // starved one.
  template <typename Scenario>
  void retry_if_starved(Scenario scenario) {
    constexpr double kStarvedS = 0.05;  // the shortest deadline here: 75 ms LIDAR freshness
    constexpr int kAttempts = 3;
    for (int attempt = 1;; ++attempt) {
      ::testing::TestPartResultArray failures;
      {
        ::testing::ScopedFakeTestPartResultReporter intercept(
            ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &failures);
        scenario();
        sample_runqueue_waits();
      }
      const double waited = most_waited_s_;
      const bool starved = waited >= kStarvedS;
      if (failures.size() == 0) return;
      if (!starved || attempt == kAttempts) {
        for (int i = 0; i < failures.size(); ++i) {
          const ::testing::TestPartResult& f = failures.GetTestPartResult(i);
          ADD_FAILURE_AT(f.file_name() != nullptr ? f.file_name() : "?", f.line_number())
              << f.message() << "\n(attempt " << attempt << "; the daemon's most starved thread "
              << "waited " << waited << " s for the CPU)";
        }
        return;
      }
      ::testing::Test::RecordProperty("starved_attempt_" + std::to_string(attempt),
                                      std::to_string(waited));
      std::cerr << "attempt " << attempt << " failed while a daemon thread had waited " << waited
                << " s for the CPU: starved, not wrong; again from a fresh daemon\n";
      restart();
    }
  }

  // The scenario of DaemonProcess.RecordsARunThatReplaysIdentically, run by retry_if_starved.
  void records_a_run_that_replays_identically();

  // Back to the state SetUp left: no daemon, an empty directory.
  void restart() {
    if (daemon_pid_ > 0) {
      ::kill(daemon_pid_, SIGKILL);
      ::waitpid(daemon_pid_, nullptr, 0);
      daemon_pid_ = -1;
    }
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    most_waited_s_ = 0.0;
  }

  // What tells a starved daemon from a faulty one, for failure messages: the loop's own timing,
  // whether it got SCHED_FIFO, and the supervisor's verdict.
  static std::string evidence(const json& s) {
    const json& loop = s["loop"];
    return "loop: " + std::to_string(loop["overruns"].get<long>()) + " overruns, wake lateness " +
           loop["wake_lateness_us"].dump() + " us, SCHED_FIFO " +
           loop["rt"]["fifo_obtained"].dump() + "; safety " + s["safety"]["state"].dump() + " (" +
           s["safety"]["reason"].dump() + "); truck " + s["sim"]["truck"].dump();
  }

  fs::path dir_;
  std::string socket_;
  pid_t daemon_pid_ = -1;
  double most_waited_s_ = 0.0;  // of the current daemon's threads (sample_runqueue_waits)
};

TEST_F(DaemonProcess, VersionAndHelp) {
  const ProcessResult v = run(std::string(FORKLIFTD_BIN) + " --version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_EQ(v.out, "forkliftd 0.1.0\n");
  const ProcessResult c = run(std::string(FORKLIFTCTL_BIN) + " --version");
  EXPECT_EQ(c.exit_code, 0);
  EXPECT_EQ(c.out, "forkliftctl 0.1.0\n");
  const ProcessResult h = run(std::string(FORKLIFTD_BIN) + " --help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("--run-for"), std::string::npos);
  EXPECT_EQ(run(std::string(FORKLIFTD_BIN) + " --bogus").exit_code, 2);
  EXPECT_EQ(run(std::string(FORKLIFTD_BIN)).exit_code, 2);  // --config is required
  EXPECT_EQ(run(std::string(FORKLIFTCTL_BIN) + " jog --speed fast --steer 0").exit_code, 2);
}

TEST_F(DaemonProcess, ConfigurationErrorsExitTwoWithFileLineColumn) {
  const auto check = [&](const std::string& name, const std::string& text,
                         const std::string& expected) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    const ProcessResult r = run(std::string(FORKLIFTD_BIN) + " --config " + path.string());
    EXPECT_EQ(r.exit_code, 2) << name;
    EXPECT_EQ(r.err, path.string() + expected + "\n") << name;
  };
  check("wrong-type.toml", "[loop]\nrate_hz = \"fast\"\n[vehicle]\ncan = \"sim:truck\"\n",
        ":2:11: error: 'loop.rate_hz' must be a number, not string");
  check("unknown-key.toml", "[vehicle]\ncan = \"sim:truck\"\ncann = \"x\"\n",
        ":3:1: error: unknown key 'vehicle.cann'");
  check("missing-key.toml", "[vehicle]\nwheelbase_m = 1.6\n",
        ":1:1: error: missing required key 'vehicle.can'");
  const ProcessResult missing =
      run(std::string(FORKLIFTD_BIN) + " --config " + (dir_ / "none.toml").string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("none.toml:1:1: error: cannot be read (No such file or directory)"),
            std::string::npos);
  const ProcessResult bad_duration =
      run(std::string(FORKLIFTD_BIN) + " --config " + sim_config().string() + " --run-for soon");
  EXPECT_EQ(bad_duration.exit_code, 2);
}

TEST_F(DaemonProcess, RunForWritesEveryStatisticsField) {
  retry_if_starved([&] {
    const ProcessResult r = run(std::string(FORKLIFTD_BIN) + " --config " + sim_config().string() +
                                " --run-for 2s --stats-json " + (dir_ / "s.json").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json s = json::parse(slurp(dir_ / "s.json"));
    for (const char* key : {"cycles", "period_us", "overruns", "skipped_cycles",
                            "loop_heap_allocations", "wake_lateness_us", "exec_us"}) {
      EXPECT_TRUE(s.contains(key)) << key;
    }
    for (const char* group : {"wake_lateness_us", "exec_us"}) {
      for (const char* key : {"p50", "p99", "max"}) {
        EXPECT_TRUE(s[group][key].is_number()) << group << "." << key;
      }
      EXPECT_LE(s[group]["p50"].get<double>(), s[group]["p99"].get<double>());
      EXPECT_LE(s[group]["p99"].get<double>(), s[group]["max"].get<double>());
    }
    EXPECT_DOUBLE_EQ(s["period_us"].get<double>(), 10000.0);
    EXPECT_EQ(s["loop_heap_allocations"], 0);
    // 2 s at 100 Hz plus the controlled stop; skipped periods do not count as cycles.
    const auto cycles = s["cycles"].get<std::uint64_t>();
    EXPECT_GE(cycles + s["skipped_cycles"].get<std::uint64_t>(), 200U);
    EXPECT_LT(cycles, 2000U);
    EXPECT_NE(r.out.find("loop heap allocations"), std::string::npos);  // printed at exit
  });
}

// sim.toml's three simulated Hokuyos, read by the real driver over loopback TCP.
TEST_F(DaemonProcess, ReadsThreeSimulatedLidarsOverTcp) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "20s");
    const json s = wait_for(
        [](const json& st) {
          for (const char* name : {"tine", "left", "right"}) {
            const json& l = st["devices"]["lidars"][name];
            if (l["state"] != "streaming" || l["scans_taken"].get<int>() < 20) return false;
          }
          return true;
        },
        8.0);
    for (const char* name : {"tine", "left", "right"}) {
      const json& l = s["devices"]["lidars"][name];
      EXPECT_EQ(l["state"], "streaming") << name;
      EXPECT_EQ(l["url"].get<std::string>().rfind("tcp://127.0.0.1:", 0), 0U) << name;
      EXPECT_EQ(l["points"], 1081) << name;
      EXPECT_GT(l["valid_points"].get<int>(), 100) << name;  // the ground, the pallet
      EXPECT_GE(l["scans_taken"].get<int>(), 20) << name;
      EXPECT_EQ(l["errors"]["checksum"], 0) << name;
      EXPECT_GE(l["clock"]["syncs"].get<int>(), 1) << name;
      EXPECT_EQ(s["sim"]["hokuyos"][name]["connections"], 1) << name;
    }
    const ProcessResult text = ctl("status");
    EXPECT_NE(text.out.find("lidar     tine  tcp://127.0.0.1:"), std::string::npos) << text.out;
  });
}

// forkliftd --record through its [record] table (a path relative to the configuration file):
// a jog, a pickup directive and an abort go into the recording while the loop allocates nothing,
// and forkliftctl replay re-runs it with every detection and decision as recorded.
TEST_F(DaemonProcess, RecordsARunThatReplaysIdentically) {
  retry_if_starved([&] { records_a_run_that_replays_identically(); });
}

void DaemonProcess::records_a_run_that_replays_identically() {
  const fs::path config = sim_config();
  std::ofstream(config, std::ios::app)
      << "\n[record]\ndir = \"rec\"\nsegment_mb = 4\ntotal_mb = 256\n";
  // Stopped by SIGTERM after the abort, not by --run-for: under emulation (the arm64 guest) the
  // steps below take several times their native 3 s, and the recording must hold all of them.
  start_daemon(config, "60s");
  const json active = wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
  ASSERT_EQ(active["vehicle"]["mode"], "ACTIVE") << evidence(active);
  ASSERT_EQ(ctl("jog --speed 0.2 --steer 0 --for 0.5").exit_code, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const ProcessResult pickup = ctl("pickup --from ground --voi 6.0,0.4,1.0");
  ASSERT_EQ(pickup.exit_code, 0) << pickup.err;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(ctl("abort").exit_code, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const json s = status();
  ASSERT_TRUE(s.contains("recording")) << s.dump();
  EXPECT_EQ(s["recording"]["dir"], (dir_ / "rec").string());
  EXPECT_GT(s["recording"]["cycles"].get<long>(), 100);
  EXPECT_GT(s["recording"]["scans"].get<long>(), 100);
  ::kill(daemon_pid_, SIGTERM);  // a clean stop: the recorder drains and the statistics are written
  EXPECT_EQ(wait_daemon(), 0) << slurp(dir_ / "daemon.log");
  const json stats = json::parse(slurp(dir_ / "stats.json"));
  EXPECT_EQ(stats["loop_heap_allocations"], 0);

  const ProcessResult replay =
      run(std::string(FORKLIFTCTL_BIN) + " replay --json " + (dir_ / "rec").string());
  EXPECT_EQ(replay.exit_code, 0) << replay.out << replay.err;
  const json r = json::parse(replay.out);
  EXPECT_EQ(r["identical"], true) << r.dump(2);
  EXPECT_EQ(r["decisions_compared"], true);
  EXPECT_EQ(r["source"], "forkliftd");
  EXPECT_EQ(r["missions_started"], 1);
  EXPECT_GE(r["mission_calls"].get<long>(), 2);  // the directive and the abort
  EXPECT_GT(r["cycles"].get<long>(), 300);
  EXPECT_GT(r["scans"].get<long>(), 300);
  EXPECT_EQ(r["missing_scans"], 0);
  // The CAN log is candump's format with the protocol's counters and CRCs intact.
  const ProcessResult check = run(std::string(FORKLIFTCTL_BIN) + " can check --log " +
                                  (dir_ / "rec" / "can-000001.log").string());
  EXPECT_EQ(check.exit_code, 0) << check.out;
  EXPECT_NE(check.out.find("clean"), std::string::npos) << check.out;
  // The loop file names the operator's commands too.
  EXPECT_NE(slurp(dir_ / "rec" / "loop-000001.jsonl").find("\"kind\":\"jog\""), std::string::npos);
}

TEST_F(DaemonProcess, JogMovesTheSimulatedTruck) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "20s");
    const json active =
        wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
    ASSERT_EQ(active["vehicle"]["mode"], "ACTIVE") << evidence(active);
    // Root asks for SCHED_FIFO (sim_config) and must get it, or load beside the test starves it.
    EXPECT_EQ(active["loop"]["rt"]["fifo_obtained"].get<bool>(), ::geteuid() == 0);
    const ProcessResult jog = ctl("jog --speed 0.5 --steer 10 --for 2");
    ASSERT_EQ(jog.exit_code, 0) << jog.err;
    const json moving =
        wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() > 0.45; }, 2.0);
    EXPECT_NEAR(moving["vehicle"]["speed_mps"].get<double>(), 0.5, 0.05);
    EXPECT_NEAR(moving["vehicle"]["steer_deg"].get<double>(), 10.0, 0.5);
    const json stopped = wait_for(
        [](const json& s) {
          return s["command"]["jog_remaining_s"].get<double>() == 0.0 &&
                 s["vehicle"]["speed_mps"].get<double>() == 0.0;
        },
        4.0);
    EXPECT_EQ(stopped["vehicle"]["speed_mps"].get<double>(), 0.0);
    const json& odo = stopped["vehicle"]["odometry"];
    EXPECT_GT(odo["distance_m"].get<double>(), 0.6);
    EXPECT_GT(odo["x_m"].get<double>(), 0.6);
    EXPECT_GT(odo["yaw_deg"].get<double>(), 0.0);  // turned left
    EXPECT_NEAR(odo["x_m"].get<double>(), stopped["sim"]["truck"]["x_m"].get<double>(), 0.05);
    EXPECT_NEAR(odo["y_m"].get<double>(), stopped["sim"]["truck"]["y_m"].get<double>(), 0.05);

    const ProcessResult text = ctl("status");
    EXPECT_EQ(text.exit_code, 0);
    EXPECT_NE(text.out.find("truck     mode ACTIVE"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("odometry"), std::string::npos);

    EXPECT_EQ(ctl("mast --lift 0.2 --for 1").exit_code, 0);
    const json lifted = wait_for(
        [](const json& s) { return s["vehicle"]["mast_height_m"].get<double>() > 0.15; }, 2.0);
    EXPECT_GT(lifted["vehicle"]["mast_height_m"].get<double>(), 0.15) << evidence(lifted);
    const ProcessResult second = ctl("jog --speed 0.5 --steer 0 --for 5");
    ASSERT_EQ(second.exit_code, 0) << second.err << "; " << evidence(status());
    wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() > 0.3; }, 2.0);
    EXPECT_EQ(ctl("stop").exit_code, 0);
    const json held =
        wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() == 0.0; }, 2.0);
    EXPECT_EQ(held["vehicle"]["speed_mps"].get<double>(), 0.0);
    EXPECT_EQ(held["command"]["jog_remaining_s"].get<double>(), 0.0);
    EXPECT_EQ(held["safety"]["state"], "normal");  // an operator stop is not a fault

    const ProcessResult refused = ctl("jog --speed 0.5 --steer 0 --for 99");
    EXPECT_EQ(refused.exit_code, 1);
    EXPECT_NE(refused.err.find("'for_s' must be in (0,"), std::string::npos) << refused.err;

    ::kill(daemon_pid_, SIGTERM);  // a clean stop on SIGTERM, with the statistics written
    EXPECT_EQ(wait_daemon(), 0);
    EXPECT_TRUE(fs::exists(dir_ / "stats.json"));
  });
}

// Connects to `path` and writes `bytes`; returns the descriptor (the caller closes it).
int raw_connect_and_send(const std::string& path, const std::string& bytes) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  EXPECT_EQ(::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(bytes.size()));
  return fd;
}

// Reads `count` reply lines from `fd` (2 s deadline each); fewer when the stream ends.
std::vector<json> read_replies(int fd, std::size_t count) {
  std::vector<json> replies;
  std::string buffer;
  while (replies.size() < count) {
    const auto nl = buffer.find('\n');
    if (nl != std::string::npos) {
      replies.push_back(json::parse(buffer.substr(0, nl)));
      buffer.erase(0, nl + 1);
      continue;
    }
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 2000) <= 0) break;
    char chunk[4096];
    const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) break;
    buffer.append(chunk, static_cast<std::size_t>(n));
  }
  return replies;
}

// What once ended forkliftd (a number out of range, bytes that are not UTF-8) or froze its
// socket (a client that asks and never reads): each gets an error reply or a disconnect, the
// others are served, and SIGTERM still stops the daemon at once.
TEST_F(DaemonProcess, HostileRequestsNeitherEndNorBlockTheDaemon) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "30s");
    wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
    const long overruns_before = status()["loop"]["overruns"].get<long>();
    const int hostile = raw_connect_and_send(
        socket_, "{\"cmd\":\"jog\",\"speed_mps\":1e400}\n{\"cmd\":\"st\xff\"}\n\xc3\n");
    const std::vector<json> replies = read_replies(hostile, 3);
    ::close(hostile);
    ASSERT_EQ(replies.size(), 3U);
    for (const json& r : replies) EXPECT_EQ(r["ok"], false) << r.dump();
    EXPECT_NE(replies[0]["error"].get<std::string>().find("number out of range"),
              std::string::npos);
    EXPECT_NE(replies[1]["error"].get<std::string>().find("not JSON"), std::string::npos);

    // A status reply is a few kilobytes: 2000 unread fill the socket's buffers many times over.
    std::string requests;
    for (int i = 0; i < 2000; ++i) requests += "{\"cmd\":\"status\"}\n";
    const int stalled = raw_connect_and_send(socket_, requests);
    // Served while it stalls (the old server blocked every other client until it left, 2 s and
    // more): each request of another client answered well within the stalled writer's deadline.
    double slowest_s = 0.0;
    for (int i = 0; i < 5; ++i) {
      const auto sent = std::chrono::steady_clock::now();
      const json reply = forklift::app::send_request(socket_, {{"cmd", "stop"}});
      slowest_s =
          std::max(slowest_s,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count());
      EXPECT_EQ(reply["ok"], true) << i;
    }
    ::testing::Test::RecordProperty("slowest_other_client_s", std::to_string(slowest_s));
    EXPECT_LT(slowest_s, 1.0);
    const json closed = wait_for(
        [](const json& s) { return s["command_server"]["slow_clients_closed"].get<int>() >= 1; },
        5.0);
    EXPECT_GE(closed["command_server"]["slow_clients_closed"].get<int>(), 1);
    ::close(stalled);
    // The loop kept its rate through all of it: with SCHED_FIFO (root) no load beside the test can
    // make it late, so an overrun here would be the attack's (a lock or the CPU shared with the
    // server). Without FIFO the scheduler may, and the count is only recorded.
    const json after = status();
    const long caused = after["loop"]["overruns"].get<long>() - overruns_before;
    ::testing::Test::RecordProperty("overruns_during_attack", std::to_string(caused));
    if (after["loop"]["rt"]["fifo_obtained"].get<bool>()) {
      EXPECT_EQ(caused, 0) << evidence(after);
    }

    // Stalls while the daemon stops: SIGTERM ends it anyway (the old one waited on the client).
    const int second = raw_connect_and_send(socket_, requests);
    ::kill(daemon_pid_, SIGTERM);
    EXPECT_EQ(wait_daemon(), 0);
    ::close(second);
    EXPECT_FALSE(fs::exists(socket_));  // removed on the way out
  });
}

// Cutting the daemon's command stream on the simulated bus: the truck reports a command timeout,
// brakes and stands still. (The exact time bounds are checked on virtual time in lockstep_test.)
TEST_F(DaemonProcess, CutCommandStreamStopsTheTruck) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "20s");
    wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
    ASSERT_EQ(ctl("jog --speed 0.5 --steer 0 --for 10").exit_code, 0);
    const json moving =
        wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() > 0.48; }, 3.0);
    // Before the fault: moving and never timed out. A timeout here means frames the loop did not
    // send in time, and the reaction measured below would be that one's.
    ASSERT_GT(moving["vehicle"]["speed_mps"].get<double>(), 0.48) << evidence(moving);
    ASSERT_EQ(moving["sim"]["truck"]["timeouts"], 0) << evidence(moving);
    ASSERT_EQ(ctl("sim fault --endpoint forkliftd --drop 1").exit_code, 0);
    const json s = wait_for(
        [](const json& st) {
          return st["sim"]["truck"]["timeouts"].get<int>() >= 1 &&
                 st["sim"]["truck"]["speed_mps"].get<double>() == 0.0;
        },
        3.0);
    const json& t = s["sim"]["truck"];
    EXPECT_EQ(t["timeouts"], 1);
    EXPECT_EQ(t["reason"], "COMMAND_TIMEOUT");
    EXPECT_EQ(t["mode"], "READY");
    EXPECT_EQ(t["speed_mps"].get<double>(), 0.0);
    // Both stamps are the gateway's own clock, and the timeout runs from the stream that went
    // quiet first (the streams are sent at different phases of a cycle: the newest is a few
    // milliseconds younger).
    const double reaction =
        t["stop_started_s"].get<double>() - t["oldest_valid_command_s"].get<double>();
    const double distance =
        t["odometer_m"].get<double>() - t["stop_start_odometer_m"].get<double>();
    ::testing::Test::RecordProperty("reaction_s", std::to_string(reaction));
    ::testing::Test::RecordProperty("braking_distance_m", std::to_string(distance));
    EXPECT_GE(reaction, 0.1 - 1e-6);
    EXPECT_LT(reaction, 0.5);  // steps every 10 ms, but a sanitizer may hold its thread back
    EXPECT_LT(distance, 0.5 * 0.5 / (2 * 1.5) + 1e-3);  // braking part of docs/sim-truck.md
    // The daemon saw the truck drop out through the feedback it still receives, and latched.
    const json latched =
        wait_for([](const json& st) { return st["safety"]["state"] == "latched"; }, 2.0);
    EXPECT_EQ(latched["vehicle"]["reason"], "COMMAND_TIMEOUT");
    EXPECT_EQ(latched["safety"]["state"], "latched");
    EXPECT_EQ(latched["safety"]["reason"], "truck fault");
    EXPECT_FALSE(latched["safety"]["relay_enable"].get<bool>());
    // Motion is refused until the operator resets; after the reset the truck engages again.
    const ProcessResult refused = ctl("jog --speed 0.3 --steer 0 --for 1");
    EXPECT_EQ(refused.exit_code, 1);
    EXPECT_NE(refused.err.find("the safety supervisor is latched (truck fault)"), std::string::npos)
        << refused.err;
    ASSERT_EQ(ctl("sim fault --clear").exit_code, 0);
    ASSERT_EQ(ctl("reset").exit_code, 0);
    const json again = wait_engaged();
    EXPECT_EQ(again["vehicle"]["mode"], "ACTIVE");
    EXPECT_EQ(ctl("jog --speed 0.3 --steer 0 --for 1").exit_code, 0);
  });
}

// The e-stop chain on the daemon's GPIO input (sim.toml: the simulated world's chip): latched at
// once, relay dropped, and neither a reset while pressed nor a release alone restarts the truck.
TEST_F(DaemonProcess, EstopButtonLatchesUntilReleasedAndReset) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "30s");
    wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
    ASSERT_EQ(ctl("jog --speed 0.5 --steer 0 --for 10").exit_code, 0);
    wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() > 0.3; }, 3.0);
    ASSERT_EQ(ctl("sim fault --estop-button true").exit_code, 0);
    const json pressed = wait_for(
        [](const json& s) {
          return s["safety"]["state"] == "latched" && s["sim"]["truck"]["speed_mps"] == 0.0;
        },
        3.0);
    EXPECT_EQ(pressed["safety"]["state"], "latched");
    EXPECT_EQ(pressed["safety"]["reason"], "e-stop");
    EXPECT_FALSE(pressed["safety"]["relay_enable"].get<bool>());
    EXPECT_FALSE(pressed["safety"]["beacon"].get<bool>());
    EXPECT_TRUE(pressed["devices"]["gpio"]["estop"]["pressed"].get<bool>());
    EXPECT_EQ(pressed["devices"]["gpio"]["estop"]["presses"], 1);
    EXPECT_FALSE(pressed["sim"]["gpio"]["relay"].get<bool>());
    EXPECT_EQ(pressed["sim"]["truck"]["speed_mps"].get<double>(), 0.0);
    const ProcessResult text = ctl("status");
    EXPECT_NE(text.out.find("e-stop PRESSED"), std::string::npos) << text.out;

    const ProcessResult refused = ctl("jog --speed 0.3 --steer 0 --for 1");
    EXPECT_EQ(refused.exit_code, 1);
    EXPECT_NE(refused.err.find("latched (e-stop)"), std::string::npos) << refused.err;
    // The reset is taken (the loop counts it), but the chain is still open: still latched.
    const int commands = status()["command"]["operator_commands"].get<int>();
    ASSERT_EQ(ctl("reset").exit_code, 0);
    const json after_reset = wait_for(
        [commands](const json& s) {
          return s["command"]["operator_commands"].get<int>() > commands;
        },
        3.0);
    EXPECT_GT(after_reset["command"]["operator_commands"].get<int>(), commands);
    EXPECT_EQ(after_reset["safety"]["state"], "latched");
    ASSERT_EQ(ctl("sim fault --estop-button false").exit_code, 0);
    const json released = wait_for(
        [](const json& s) { return !s["devices"]["gpio"]["estop"]["pressed"].get<bool>(); }, 3.0);
    EXPECT_FALSE(released["devices"]["gpio"]["estop"]["pressed"].get<bool>());
    EXPECT_EQ(released["safety"]["state"], "latched");  // a release alone restarts nothing
    ASSERT_EQ(ctl("reset").exit_code, 0);
    const json again = wait_engaged();
    EXPECT_EQ(again["safety"]["state"], "normal");
    EXPECT_TRUE(again["safety"]["relay_enable"].get<bool>());
    EXPECT_EQ(ctl("jog --speed 0.3 --steer 0 --for 1").exit_code, 0);
  });
}

// Driving towards a pallet needs the tine LIDAR: when it goes silent the daemon stops the truck.
// The exact bound (3 scan periods + 1 cycle) is checked on virtual time in
// fault_injection_test.cpp; here the daemon's own loop-time stamps show it, with room for a
// loaded machine.
TEST_F(DaemonProcess, TineLidarStallWhileApproachingStopsTheTruck) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "30s");
    wait_for([](const json& s) { return s["vehicle"]["mode"] == "ACTIVE"; }, 3.0);
    ASSERT_EQ(ctl("jog --speed 0.3 --steer 0 --for 10 --mode approach").exit_code, 0);
    const json moving =
        wait_for([](const json& s) { return s["vehicle"]["speed_mps"].get<double>() > 0.2; }, 3.0);
    ASSERT_EQ(moving["safety"]["state"], "normal") << moving["safety"].dump();
    ASSERT_EQ(ctl("sim fault --lidar tine --lidar-stall 3").exit_code, 0);
    const json stopped =
        wait_for([](const json& s) { return s["safety"]["state"] != "normal"; }, 3.0);
    EXPECT_EQ(stopped["safety"]["reason"], "lidar lost");
    const double reaction = stopped["safety"]["since_s"].get<double>() -
                            stopped["devices"]["lidars"]["tine"]["last_scan_s"].get<double>();
    ::testing::Test::RecordProperty("lidar_reaction_s", std::to_string(reaction));
    EXPECT_GE(reaction, 0.075);
    EXPECT_LT(reaction, 0.075 + 0.1);
    const json still = wait_for(
        [](const json& s) { return s["sim"]["truck"]["speed_mps"].get<double>() == 0.0; }, 3.0);
    EXPECT_EQ(still["sim"]["truck"]["speed_mps"].get<double>(), 0.0);
  });
}

// The Modbus mast sensor going silent: the mast is inhibited and the truck may only crawl.
TEST_F(DaemonProcess, MastSensorSilentInhibitsTheMastAndLimitsToCrawl) {
  retry_if_starved([&] {
    start_daemon(sim_config(), "30s");
    const json up = wait_for(
        [](const json& s) {
          const json& m = s["devices"]["mast_sensor"];
          return s["vehicle"]["mode"] == "ACTIVE" && m.is_object() && m["fresh"] == true;
        },
        3.0);
    ASSERT_EQ(up["devices"]["mast_sensor"]["fresh"], true);
    EXPECT_NEAR(up["devices"]["mast_sensor"]["lift_height_m"].get<double>(),
                up["sim"]["truck"]["mast_height_m"].get<double>(), 0.002);
    ASSERT_EQ(ctl("sim fault --mast-sensor silent").exit_code, 0);
    const json lost = wait_for(
        [](const json& s) {
          return s["safety"]["mast_inhibited"] == true &&
                 s["devices"]["mast_sensor"]["fresh"] == false;
        },
        3.0);
    EXPECT_TRUE(lost["safety"]["mast_inhibited"].get<bool>());
    EXPECT_EQ(lost["safety"]["state"], "normal");  // not a stop
    EXPECT_GT(lost["devices"]["mast_sensor"]["timeouts"].get<int>(), 0);
    // Asked for 1.0 m/s: once the truck has driven a good stretch (time to reach any speed), it
    // crawls.
    const double odometer = status()["sim"]["truck"]["odometer_m"].get<double>();
    ASSERT_EQ(ctl("jog --speed 1.0 --steer 0 --for 4").exit_code, 0);
    const json crawl = wait_for(
        [odometer](const json& s) {
          return s["sim"]["truck"]["odometer_m"].get<double>() > odometer + 0.3;
        },
        4.0);
    EXPECT_LE(crawl["sim"]["truck"]["speed_mps"].get<double>(), 0.2 + 0.02) << evidence(crawl);
    EXPECT_GT(crawl["sim"]["truck"]["speed_mps"].get<double>(), 0.1) << evidence(crawl);
    ASSERT_EQ(ctl("sim fault --mast-sensor none").exit_code, 0);
    const json back =
        wait_for([](const json& s) { return s["safety"]["mast_inhibited"] == false; }, 3.0);
    EXPECT_FALSE(back["safety"]["mast_inhibited"].get<bool>());
  });
}

// The same daemon with the simulated mast sensor on Modbus RTU over a pty (sim:mast-rtu): the
// libmodbus RTU client opens the pty's slave side as it would /dev/ttyUSB0.
TEST_F(DaemonProcess, MastSensorOverRtuOnAPty) {
  retry_if_starved([&] {
    fs::path config = sim_config();
    std::string text = slurp(config);
    const std::string from = "url = \"sim:mast\"";
    text.replace(text.find(from), from.size(), "url = \"sim:mast-rtu\"");
    std::ofstream(config) << text;
    start_daemon(config, "20s");
    const json up = wait_for(
        [](const json& s) {
          const json& m = s["devices"]["mast_sensor"];  // null until the loop's first status
          return m.is_object() && m["fresh"] == true && m["cycles"].get<int>() >= 10;
        },
        3.0);
    const json& m = up["devices"]["mast_sensor"];
    EXPECT_EQ(m["url"].get<std::string>().rfind("modbus-rtu:///dev/pts/", 0), 0U) << m.dump();
    EXPECT_EQ(m["fresh"], true);
    EXPECT_GE(m["cycles"].get<int>(), 10);
    EXPECT_EQ(m["crc_errors"], 0);
    EXPECT_NEAR(m["lift_height_m"].get<double>(), up["sim"]["truck"]["mast_height_m"].get<double>(),
                0.002);
    EXPECT_EQ(up["safety"]["state"], "normal");
    EXPECT_FALSE(up["safety"]["mast_inhibited"].get<bool>());
  });
}

// Type=notify: READY once the loop runs, WATCHDOG while it runs, STOPPING at the end; plain log
// lines without timestamps when the journal is the output.
TEST_F(DaemonProcess, TalksToSystemd) {
  retry_if_starved([&] {
    const std::string notify_path = (dir_ / "notify.sock").string();
    const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(fd, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", notify_path.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    // Read while the daemon runs: a full datagram queue would block its sd_notify() calls.
    std::vector<std::string> messages;
    std::atomic<bool> done{false};
    std::thread reader([&] {
      char buf[512];
      // After the daemon exited, what it sent is already queued: drain it, then stop.
      for (;;) {
        const bool finishing = done.load();
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, finishing ? 0 : 50) <= 0) {
          if (finishing) break;
          continue;
        }
        const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
        if (n > 0) messages.emplace_back(buf, static_cast<std::size_t>(n));
      }
    });
    start_daemon(sim_config(), "2s",
                 {{"NOTIFY_SOCKET", notify_path},
                  {"WATCHDOG_USEC", "400000"},
                  {"JOURNAL_STREAM", "8:12345"}});
    EXPECT_EQ(wait_daemon(), 0);
    done.store(true);
    reader.join();
    ::close(fd);
    const auto count = [&](const std::string& text) {
      return std::count_if(messages.begin(), messages.end(),
                           [&](const std::string& m) { return m.find(text) != std::string::npos; });
    };
    EXPECT_EQ(count("READY=1"), 1);
    EXPECT_GE(count("STATUS="), 1);
    EXPECT_GE(count("WATCHDOG=1"), 5);  // every 0.2 s for 2 s
    EXPECT_EQ(count("STOPPING=1"), 1);
    // Journal output: "<N>level message" (the priority journald reads), no timestamp.
    std::istringstream log(slurp(dir_ / "daemon.log"));
    std::string line;
    int lines = 0;
    int warnings = 0;
    while (std::getline(log, line)) {
      ++lines;
      warnings += line.rfind("<4>warning ", 0) == 0 ? 1 : 0;
      EXPECT_TRUE(line.rfind("<6>info ", 0) == 0 || line.rfind("<4>warning ", 0) == 0) << line;
    }
    EXPECT_GT(lines, 2);
    EXPECT_GE(warnings, 1);  // the supervisor's latch at shutdown
  });
}

// forkliftctl detect on what is not a scan file: exit 2 with the reason, never 0 with silence.
TEST_F(DaemonProcess, CtlDetectRefusesDirectoriesAndValuesNoScanHas) {
  const ProcessResult dir = ctl("detect pallet --scan " + dir_.string());
  EXPECT_EQ(dir.exit_code, 2);
  EXPECT_EQ(dir.out, "");
  EXPECT_NE(dir.err.find(dir_.string() + ": is a directory, not a scan file"), std::string::npos)
      << dir.err;
  const ProcessResult truck =
      ctl("detect truck --left " + dir_.string() + " --right " + dir_.string());
  EXPECT_EQ(truck.exit_code, 2);

  const fs::path scans = dir_ / "scans.jsonl";
  {
    std::ofstream out(scans);
    out << R"({"angle_min": -0.5, "angle_increment": 0.01, "ranges": [2.0, 2.0, 2.0]})" << '\n'
        << R"({"angle_min": -0.5, "angle_increment": 0.01, "ranges": [2.0], "voi": [2, 0, -1]})"
        << '\n';
  }
  const ProcessResult line = ctl("detect pallet --scan " + scans.string());
  EXPECT_EQ(line.exit_code, 2);
  EXPECT_NE(line.out.find("scan 0"), std::string::npos) << line.out;  // the good line, printed
  EXPECT_NE(
      line.err.find(scans.string() + ":2: \"voi\": the VOI's radius must be in (0, 50] m, not -1"),
      std::string::npos)
      << line.err;
  const ProcessResult flag = ctl("detect pallet --scan " + scans.string() + " --voi 2,0,-1");
  EXPECT_EQ(flag.exit_code, 2);
  EXPECT_NE(flag.err.find("--voi must be X,Y,R"), std::string::npos) << flag.err;
}

TEST_F(DaemonProcess, CtlRefusesADirectoryAsCandumpLogOrScenario) {
  const ProcessResult log = ctl("can check --log " + dir_.string());
  EXPECT_EQ(log.exit_code, 2);
  EXPECT_NE(log.err.find(dir_.string() + ": is a directory, not a candump log"), std::string::npos)
      << log.err;
  EXPECT_EQ(log.out, "");  // no summary of an empty "log"
  const ProcessResult scenario = ctl("sim campaign --trials 1 --scenario " + dir_.string());
  EXPECT_EQ(scenario.exit_code, 2);
  EXPECT_NE(scenario.err.find(dir_.string() + ":1:1: error: is a directory, not a scenario file"),
            std::string::npos)
      << scenario.err;
}

TEST_F(DaemonProcess, CtlWithoutDaemonFailsClearly) {
  const ProcessResult r = ctl("status");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot reach forkliftd at " + socket_), std::string::npos) << r.err;
}

}  // namespace
