#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <string>

#include "hal/linux/sd_notifier.hpp"
#include "hal/linux/unique_fd.hpp"

namespace forklift::hal {
namespace {

// Sets or unsets environment variables for one test and restores them after.
class EnvGuard {
 public:
  EnvGuard() {
    for (const char* name : kNames) {
      const char* v = getenv(name);
      saved_.push_back(v ? std::optional<std::string>(v) : std::nullopt);
      unsetenv(name);
    }
  }
  ~EnvGuard() {
    for (std::size_t i = 0; i < std::size(kNames); ++i) {
      if (saved_[i])
        setenv(kNames[i], saved_[i]->c_str(), 1);
      else
        unsetenv(kNames[i]);
    }
  }

 private:
  static constexpr const char* kNames[] = {"NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID"};
  std::vector<std::optional<std::string>> saved_;
};

struct NotifySocket {
  UniqueFd fd;
  std::string path;
};

NotifySocket bind_notify_socket() {
  NotifySocket s;
  s.path = "/tmp/forklift-hal-notify-" + std::to_string(getpid()) + ".sock";
  unlink(s.path.c_str());
  s.fd = UniqueFd(socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, s.path.c_str(), sizeof addr.sun_path - 1);
  EXPECT_EQ(bind(s.fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  return s;
}

std::string receive(const NotifySocket& s) {
  std::array<char, 512> buf{};
  const ssize_t n = recv(s.fd.get(), buf.data(), buf.size(), 0);
  return n > 0 ? std::string(buf.data(), static_cast<std::size_t>(n)) : std::string();
}

TEST(SdNotifier, IsANoOpWithoutNotifySocket) {
  EnvGuard env;
  SdNotifier notifier;
  EXPECT_EQ(notifier.watchdog_interval_s(), 0.0);
  // Nothing to observe but that these return and nothing was sent to a socket we listen on.
  auto s = bind_notify_socket();
  notifier.ready();
  notifier.status("running");
  notifier.watchdog();
  notifier.stopping();
  EXPECT_EQ(receive(s), "");
  unlink(s.path.c_str());
}

TEST(SdNotifier, SendsReadyStatusWatchdogAndStoppingToNotifySocket) {
  EnvGuard env;
  auto s = bind_notify_socket();
  setenv("NOTIFY_SOCKET", s.path.c_str(), 1);
  SdNotifier notifier;
  notifier.ready();
  EXPECT_EQ(receive(s), "READY=1");
  notifier.status("3 lidars ok\nREADY=1");
  EXPECT_EQ(receive(s), "STATUS=3 lidars ok READY=1");
  notifier.watchdog();
  EXPECT_EQ(receive(s), "WATCHDOG=1");
  notifier.stopping();
  EXPECT_EQ(receive(s), "STOPPING=1");
  unlink(s.path.c_str());
}

TEST(SdNotifier, ReadsTheWatchdogInterval) {
  EnvGuard env;
  setenv("WATCHDOG_USEC", "2500000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  SdNotifier notifier;
  EXPECT_DOUBLE_EQ(notifier.watchdog_interval_s(), 2.5);
}

TEST(SdNotifier, IgnoresAWatchdogMeantForAnotherProcess) {
  EnvGuard env;
  setenv("WATCHDOG_USEC", "2500000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1);
  SdNotifier notifier;
  EXPECT_EQ(notifier.watchdog_interval_s(), 0.0);
}

TEST(NullNotifier, ReportsNoWatchdog) {
  NullNotifier n;
  n.ready();
  EXPECT_EQ(n.watchdog_interval_s(), 0.0);
}

}  // namespace
}  // namespace forklift::hal
