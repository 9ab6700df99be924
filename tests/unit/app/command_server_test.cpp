#include "app/command_server.hpp"

#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pwd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <thread>
#include <vector>

namespace forklift::app {
namespace {

// Polls `condition` (a server counter, read on its own thread's terms) until it holds or
// `timeout` passes; returns whether it held.
template <typename Condition>
bool wait_until(Condition condition, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// A socket in this process's own directory (the server refuses /tmp itself: anyone may write).
std::string temp_socket(const char* name) {
  const std::string dir = "/tmp/forklift-test-" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0755);
  return dir + "/" + name + ".sock";
}

// A client that speaks raw bytes: connects, writes, reads lines with a deadline.
class RawClient {
 public:
  explicit RawClient(const std::string& path) : fd_(::socket(AF_UNIX, SOCK_STREAM, 0)) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~RawClient() { ::close(fd_); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  [[nodiscard]] bool connected() const { return connected_; }
  [[nodiscard]] int fd() const { return fd_; }
  bool send_all(const std::string& bytes) const {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) ==
           static_cast<ssize_t>(bytes.size());
  }
  // The next line, or "" at end of stream or after `timeout_ms` without one.
  std::string read_line(int timeout_ms = 2000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (buffer_.find('\n') == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) return "";
      char chunk[4096];
      const ssize_t n = ::recv(fd_, chunk, sizeof(chunk), 0);
      if (n <= 0) return "";
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
    const std::string line = buffer_.substr(0, buffer_.find('\n'));
    buffer_.erase(0, line.size() + 1);
    return line;
  }
  // Whether the server closed the connection within `timeout_ms` (what it still sent is read).
  bool closed_by_server(int timeout_ms) const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof(chunk), 0);
      if (n <= 0) return true;
    }
  }

 private:
  int fd_;
  bool connected_ = false;
  std::string buffer_;
};

nlohmann::json ok_handler(const nlohmann::json& r) {
  return {{"ok", true}, {"cmd", r["cmd"]}};
}

TEST(CommandServer, AnswersJsonLinesThroughTheHandler) {
  const std::string path = temp_socket("answers");
  CommandServer server(path, 0660, [](const nlohmann::json& r) -> nlohmann::json {
    if (r["cmd"] == "echo") return {{"ok", true}, {"echo", r["value"]}};
    throw std::invalid_argument("unknown command");
  });
  const nlohmann::json reply = send_request(path, {{"cmd", "echo"}, {"value", 42}});
  EXPECT_EQ(reply["ok"], true);
  EXPECT_EQ(reply["echo"], 42);
  const nlohmann::json refused = send_request(path, {{"cmd", "dance"}});
  EXPECT_EQ(refused["ok"], false);
  EXPECT_EQ(refused["error"], "unknown command");
  EXPECT_EQ(server.requests_served(), 2U);
}

TEST(CommandServer, SocketHasTheConfiguredMode) {
  const std::string path = temp_socket("mode");
  CommandServer server(path, 0660, [](const nlohmann::json&) { return nlohmann::json{}; });
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660U);
}

TEST(CommandServer, RejectsMalformedRequests) {
  const std::string path = temp_socket("malformed");
  CommandServer server(path, 0600, [](const nlohmann::json&) -> nlohmann::json {
    return {{"ok", true}};
  });
  // Raw bytes: not JSON, and JSON without "cmd".
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  const std::string requests = "hello\n{\"value\": 1}\n";
  ASSERT_EQ(::write(fd, requests.data(), requests.size()), static_cast<ssize_t>(requests.size()));
  std::string replies;
  char buf[1024];
  while (std::count(replies.begin(), replies.end(), '\n') < 2) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    ASSERT_GT(n, 0);
    replies.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const auto first = nlohmann::json::parse(replies.substr(0, replies.find('\n')));
  const auto second = nlohmann::json::parse(replies.substr(replies.find('\n') + 1));
  EXPECT_EQ(first["ok"], false);
  EXPECT_NE(first["error"].get<std::string>().find("not JSON"), std::string::npos);
  EXPECT_EQ(second["ok"], false);
  EXPECT_EQ(second["error"], "request needs a string field \"cmd\"");
}

// nlohmann throws out_of_range for a number it cannot hold; once, that ended the daemon.
TEST(CommandServer, ANumberOutOfRangeIsAnErrorReplyAndTheServerStaysUp) {
  const std::string path = temp_socket("overflow");
  CommandServer server(path, 0600, ok_handler);
  RawClient c(path);
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(c.send_all("{\"cmd\":\"jog\",\"speed_mps\":1e400}\n"));
  const auto reply = nlohmann::json::parse(c.read_line());
  EXPECT_EQ(reply["ok"], false);
  EXPECT_NE(reply["error"].get<std::string>().find("request has a number out of range"),
            std::string::npos)
      << reply.dump();
  EXPECT_EQ(send_request(path, {{"cmd", "status"}})["ok"], true);
}

// A byte that is not UTF-8: the parser's message quotes it, and dumping that once threw.
TEST(CommandServer, InvalidUtf8IsAnErrorReplyInValidUtf8) {
  const std::string path = temp_socket("utf8");
  CommandServer server(path, 0600, [](const nlohmann::json& r) -> nlohmann::json {
    // A handler that echoes what it got (as the daemon's error messages do).
    throw std::invalid_argument("unknown command " + r["cmd"].get<std::string>());
  });
  RawClient c(path);
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(c.send_all("{\"cmd\":\"st\xff\xfe\"}\n\xc3\n"));
  for (int i = 0; i < 2; ++i) {
    const std::string line = c.read_line();
    ASSERT_FALSE(line.empty()) << "reply " << i;
    const auto reply = nlohmann::json::parse(line);  // parses: the reply is valid UTF-8
    EXPECT_EQ(reply["ok"], false);
    EXPECT_NE(reply["error"].get<std::string>().find("not JSON"), std::string::npos)
        << reply.dump();
  }
  // A valid string the handler puts into its message comes back whole.
  ASSERT_TRUE(c.send_all("{\"cmd\":\"tanz\"}\n"));
  EXPECT_EQ(nlohmann::json::parse(c.read_line())["error"], "unknown command tanz");
}

// A client that sends requests and never reads its replies: while its replies wait (it stays
// connected), every other client is served; it is disconnected when its replies have waited the
// write deadline, or at once when it asks for more than its queue holds; and the server's
// shutdown does not wait for it. (No wall-clock bound here: the old server blocked for as long
// as the client stayed, so each step below would hang, not merely be slow.)
std::string requests_of(int n) {
  std::string requests;
  for (int i = 0; i < n; ++i) requests += "{\"cmd\":\"status\"}\n";
  return requests;
}

TEST(CommandServer, AClientThatDoesNotReadBlocksNobody) {
  const std::string path = temp_socket("stall");
  CommandServerLimits limits;
  limits.write_deadline = std::chrono::milliseconds(600000);  // it stays for the whole test
  limits.max_queued_bytes = 8 * 1024 * 1024;
  const std::string pad(32 * 1024, 'x');
  auto server = std::make_unique<CommandServer>(
      path, 0600,
      [&pad](const nlohmann::json&) -> nlohmann::json {
        return {{"ok", true}, {"pad", pad}};
      },
      limits);
  RawClient stalled(path);
  ASSERT_TRUE(stalled.connected());
  // 64 replies of 32 KiB: 2 MiB, several times what the socket buffers hold.
  ASSERT_TRUE(stalled.send_all(requests_of(64)));
  wait_until([&] { return server->requests_served() >= 64; }, std::chrono::seconds(20));
  ASSERT_EQ(server->requests_served(), 64U);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(send_request(path, {{"cmd", "stop"}}, 5.0)["ok"], true);
  EXPECT_EQ(server->slow_clients_closed(), 0U);  // served while the stalled one still waited
  server.reset();  // returns with the stalled client connected (a blocking shutdown would hang)
}

TEST(CommandServer, AClientThatDoesNotReadIsClosedAtTheWriteDeadline) {
  const std::string path = temp_socket("deadline");
  CommandServerLimits limits;
  limits.write_deadline = std::chrono::milliseconds(300);
  limits.max_queued_bytes = 8 * 1024 * 1024;
  const std::string pad(32 * 1024, 'x');
  CommandServer server(
      path, 0600,
      [&pad](const nlohmann::json&) -> nlohmann::json {
        return {{"ok", true}, {"pad", pad}};
      },
      limits);
  RawClient stalled(path);
  ASSERT_TRUE(stalled.send_all(requests_of(64)));
  // Not reading (reading would be progress): the server's own count says when it gave up.
  wait_until([&] { return server.slow_clients_closed() > 0; }, std::chrono::seconds(20));
  EXPECT_EQ(server.slow_clients_closed(), 1U);
  EXPECT_TRUE(stalled.closed_by_server(5000));  // what was sent, then the end of the stream
}

// A client that sends its requests and shuts down its writing side (as `socat` or `nc -N` do at
// the end of their input) gets every answer, then the end of the stream.
TEST(CommandServer, AHalfClosedClientGetsEveryAnswer) {
  const std::string path = temp_socket("half");
  CommandServer server(path, 0600, ok_handler);
  RawClient c(path);
  ASSERT_TRUE(c.send_all(requests_of(3)));
  ASSERT_EQ(::shutdown(c.fd(), SHUT_WR), 0);
  for (int i = 0; i < 3; ++i) {
    const std::string line = c.read_line(5000);
    ASSERT_FALSE(line.empty()) << "reply " << i;
    EXPECT_EQ(nlohmann::json::parse(line)["ok"], true);
  }
  EXPECT_TRUE(c.closed_by_server(5000));
  EXPECT_EQ(server.requests_served(), 3U);
}

// A client with hundreds of requests waiting is answered one request a round, between the
// others': another client's request comes after a few of the flood's, not after all it sent at
// once (the server answered every line of a 4 KiB read before looking at anyone else).
TEST(CommandServer, ManyWaitingRequestsOfOneClientDoNotDelayAnother) {
  const std::string path = temp_socket("fair");
  std::vector<int> order;  // written by the server's thread only, read after it stopped
  order.reserve(1024);
  auto server = std::make_unique<CommandServer>(
      path, 0600, [&order](const nlohmann::json& request) -> nlohmann::json {
        order.push_back(request.value("n", -1));
        std::this_thread::sleep_for(std::chrono::microseconds(500));  // a status takes a while
        return {{"ok", true}};
      });
  RawClient flood(path);
  std::string requests;
  for (int i = 0; i < 500; ++i)
    requests += "{\"cmd\":\"status\",\"n\":" + std::to_string(i) + "}\n";
  ASSERT_TRUE(flood.send_all(requests));
  // The flood is being answered before the other client connects.
  ASSERT_TRUE(wait_until([&] { return server->requests_served() >= 1; }, std::chrono::seconds(20)));
  const std::uint64_t served_before = server->requests_served();
  EXPECT_EQ(send_request(path, {{"cmd", "stop"}}, 20.0)["ok"], true);
  server.reset();
  const auto other = std::find(order.begin(), order.end(), -1);
  ASSERT_NE(other, order.end());
  const auto position = static_cast<std::size_t>(other - order.begin());
  ::testing::Test::RecordProperty("flood_requests_before_the_other", std::to_string(position));
  // The round it arrived in, plus one each for the connection and the request: a handful.
  EXPECT_LT(position, served_before + 20);
  EXPECT_LT(position, 100U);  // a single 4 KiB read holds about 150 of the flood's lines
}

TEST(CommandServer, AClientThatAsksFasterThanItReadsIsClosed) {
  const std::string path = temp_socket("flood");
  const std::string pad(64 * 1024, 'x');  // 64 replies: 4 MiB, beyond the 1 MiB queue
  CommandServerLimits limits;
  limits.write_deadline = std::chrono::milliseconds(600000);  // the queue, not the deadline
  CommandServer server(
      path, 0600,
      [&pad](const nlohmann::json&) -> nlohmann::json {
        return {{"ok", true}, {"pad", pad}};
      },
      limits);
  RawClient flood(path);
  ASSERT_TRUE(flood.send_all(requests_of(64)));
  // Not reading until the server gave up: a client that reads keeps its queue short.
  wait_until([&] { return server.slow_clients_closed() > 0; }, std::chrono::seconds(20));
  EXPECT_TRUE(flood.closed_by_server(20000));
  EXPECT_EQ(server.slow_clients_closed(), 1U);
  EXPECT_LT(server.requests_served(), 64U);  // it stopped answering when the queue was full
  EXPECT_EQ(send_request(path, {{"cmd", "stop"}}, 5.0)["ok"], true);
}

TEST(CommandServer, ClientsBeyondTheLimitAreRefusedWithAReason) {
  const std::string path = temp_socket("many");
  CommandServerLimits limits;
  limits.max_clients = 2;
  CommandServer server(path, 0600, ok_handler, limits);
  RawClient a(path);
  RawClient b(path);
  // Served, so both are the server's clients before the third comes.
  ASSERT_TRUE(a.send_all("{\"cmd\":\"status\"}\n"));
  ASSERT_TRUE(b.send_all("{\"cmd\":\"status\"}\n"));
  ASSERT_FALSE(a.read_line().empty());
  ASSERT_FALSE(b.read_line().empty());
  RawClient c(path);
  const std::string refusal = c.read_line();
  ASSERT_FALSE(refusal.empty());
  EXPECT_EQ(nlohmann::json::parse(refusal)["error"], "too many clients (2)");
  EXPECT_EQ(server.clients_refused(), 1U);
  ASSERT_TRUE(a.send_all("{\"cmd\":\"status\"}\n"));  // the first two still served
  EXPECT_EQ(nlohmann::json::parse(a.read_line())["ok"], true);
}

TEST(CommandServer, AnIdleClientIsClosed) {
  const std::string path = temp_socket("idle");
  CommandServerLimits limits;
  limits.idle_timeout = std::chrono::milliseconds(200);
  CommandServer server(path, 0600, ok_handler, limits);
  RawClient idle(path);
  ASSERT_TRUE(idle.send_all("{\"cmd\":\"status\"}\n"));
  ASSERT_FALSE(idle.read_line().empty());
  EXPECT_TRUE(idle.closed_by_server(3000));
  EXPECT_EQ(server.idle_clients_closed(), 1U);
}

// Out of descriptors, accept() fails while the connection waits in the backlog: the server
// counts it and rests instead of retrying at once (that spun a core), and serves the connection
// once descriptors are back.
TEST(CommandServer, AcceptFailingForWantOfDescriptorsBacksOffAndRecovers) {
  const std::string path = temp_socket("emfile");
  CommandServerLimits limits;
  limits.accept_backoff = std::chrono::milliseconds(50);
  CommandServer server(path, 0600, ok_handler, limits);
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  // The lowest free descriptor number is the count in use (near enough): the client's socket
  // takes the last one, the server's accept finds none.
  const int probe = ::dup(0);
  ASSERT_GE(probe, 0);
  ::close(probe);
  rlimit tight = saved;
  tight.rlim_cur = static_cast<rlim_t>(probe) + 1;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &tight), 0);
  auto client = std::make_unique<RawClient>(path);
  const bool connected = client->connected();
  const bool sent = client->send_all("{\"cmd\":\"status\"}\n");
  // The first failure, then what 200 ms more bring: one per rest of 50 ms, not thousands.
  wait_until([&] { return server.accept_failures() > 0; }, std::chrono::seconds(3));
  const std::uint64_t first = server.accept_failures();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::uint64_t failures = server.accept_failures() - first;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  ASSERT_TRUE(connected);
  ASSERT_TRUE(sent);
  EXPECT_GE(first, 1U);
  EXPECT_LE(failures, 10U);  // 200 ms / 50 ms = 4, with room for a loaded machine
  const std::string reply = client->read_line(3000);  // accepted once descriptors are back
  ASSERT_FALSE(reply.empty());
  EXPECT_EQ(nlohmann::json::parse(reply)["ok"], true);
}

TEST(PeerRole, RootAndTheServersUserOperateThenTheGroupsDecide) {
  CommandServerAccess a;
  a.operator_gid = 500;
  a.read_only_gid = 600;
  const std::vector<gid_t> none;
  const std::vector<gid_t> with_operator{100, 500};
  const std::vector<gid_t> with_reader{600};
  EXPECT_EQ(peer_role(0, 0, none, a, 1000), PeerRole::kOperator);
  EXPECT_EQ(peer_role(1000, 1000, none, a, 1000), PeerRole::kOperator);  // the daemon's user
  EXPECT_EQ(peer_role(1001, 500, none, a, 1000), PeerRole::kOperator);   // primary group
  EXPECT_EQ(peer_role(1001, 100, with_operator, a, 1000), PeerRole::kOperator);
  EXPECT_EQ(peer_role(1001, 100, with_reader, a, 1000), PeerRole::kReadOnly);
  EXPECT_EQ(peer_role(1001, 600, with_operator, a, 1000), PeerRole::kOperator);  // both: operates
  EXPECT_EQ(peer_role(1001, 100, none, a, 1000), PeerRole::kNone);
  const CommandServerAccess no_groups;
  EXPECT_EQ(peer_role(1001, 500, with_operator, no_groups, 1000), PeerRole::kNone);
}

TEST(CommandServer, RefusesADirectoryOthersMayWrite) {
  const std::string dir = "/tmp/forklift-test-" + std::to_string(::getpid()) + "-open";
  ::mkdir(dir.c_str(), 0700);
  ASSERT_EQ(::chmod(dir.c_str(), 0777), 0);
  try {
    CommandServer server(dir + "/s.sock", 0660, ok_handler);
    ADD_FAILURE() << "served in a world-writable directory";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "refusing to serve in " + dir +
                                         ": others may write to it (mode 0777); put the socket "
                                         "in a directory only the daemon owns");
  }
  try {
    CommandServer server("/tmp/forklift-in-tmp-itself.sock", 0660, ok_handler);
    ADD_FAILURE() << "served in /tmp";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("(mode 1777)"), std::string::npos) << e.what();
  }
  EXPECT_NE(::access("/tmp/forklift-in-tmp-itself.sock", F_OK), 0);  // nothing created
  ::rmdir(dir.c_str());
}

// Real users and groups, made for the test (it runs as root on the project's machines, and
// skips, saying so, elsewhere): a connecting group all are in, an operator, a reader, and one
// in neither; a user outside the socket's group cannot connect at all.
class PeerCredentials : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to create users and groups";
    tag_ = std::to_string(::getpid() % 100000);
    for (const char* g : {"flcn", "flop", "flro"}) {
      ASSERT_EQ(run("groupadd " + std::string(g) + tag_), 0) << "groupadd " << g;
    }
    ASSERT_EQ(run(useradd("flop", "-g flcn" + tag_ + " -G flop" + tag_)), 0);
    ASSERT_EQ(run(useradd("flro", "-g flcn" + tag_ + " -G flro" + tag_)), 0);
    ASSERT_EQ(run(useradd("flno", "-g flcn" + tag_)), 0);
    ASSERT_EQ(run(useradd("flout", "-g nogroup")), 0);
    created_ = true;
  }
  void TearDown() override {
    if (tag_.empty()) return;
    for (const char* u : {"flop", "flro", "flno", "flout"})
      (void)run("userdel " + std::string(u) + tag_);
    for (const char* g : {"flcn", "flop", "flro"}) (void)run("groupdel " + std::string(g) + tag_);
  }
  static int run(const std::string& command) {
    return std::system((command + " >/dev/null 2>&1").c_str());
  }
  std::string useradd(const char* name, const std::string& groups) const {
    return "useradd -M -N -s /usr/sbin/nologin " + groups + " " + name + tag_;
  }
  gid_t gid(const char* name) const { return ::getgrnam((name + tag_).c_str())->gr_gid; }

  // Runs `child(out_fd)` in a forked child after dropping to user `name` (its groups too), and
  // returns what the child wrote to `out_fd`. `child` is invoked without allocating; whether
  // its body may allocate depends on the parent having no other threads (see the callers).
  template <typename Child>
  std::string in_child_as(const char* name, const Child& child) const {
    const passwd* pw = ::getpwnam((name + tag_).c_str());
    if (pw == nullptr) return "no such user";
    const uid_t uid = pw->pw_uid;
    const gid_t primary = pw->pw_gid;
    std::vector<gid_t> groups(32);
    int n = static_cast<int>(groups.size());
    ::getgrouplist(pw->pw_name, primary, groups.data(), &n);
    groups.resize(static_cast<std::size_t>(std::max(n, 0)));
    int out[2];
    if (::pipe(out) != 0) return "pipe failed";
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::close(out[0]);
      if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(primary) != 0 ||
          ::setuid(uid) != 0) {
        ::_exit(3);
      }
      child(out[1]);
      ::_exit(0);
    }
    ::close(out[1]);
    std::string text;
    char buf[4096];
    ssize_t got;
    while ((got = ::read(out[0], buf, sizeof(buf))) > 0)
      text.append(buf, static_cast<std::size_t>(got));
    ::close(out[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return text;
  }

  // As user `name`: connect to `path`, send `requests`, and return what came back ("connect
  // failed" when the socket's permissions kept it out).
  std::string as_user(const char* name, const std::string& path, const std::string& requests,
                      int replies) const {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    return in_child_as(name, [&](int out) {
      // Only system calls from here: the parent has threads.
      const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
        (void)!::write(out, "connect failed", 14);
        return;
      }
      (void)!::write(fd, requests.data(), requests.size());
      char buf[4096];
      int lines = 0;
      while (lines < replies) {
        const ssize_t got = ::read(fd, buf, sizeof(buf));
        if (got <= 0) break;
        for (ssize_t i = 0; i < got; ++i) lines += buf[i] == '\n' ? 1 : 0;
        (void)!::write(out, buf, static_cast<std::size_t>(got));
      }
    });
  }

  // As user `name`: the text `body` returns. The body allocates, so only for tests whose
  // process has no other threads (no server running).
  template <typename Body>
  std::string as_user_run(const char* name, const Body& body) const {
    return in_child_as(name, [&](int out) {
      const std::string text = body();
      (void)!::write(out, text.data(), text.size());
    });
  }

  std::string tag_;
  bool created_ = false;
};

TEST_F(PeerCredentials, OperatorsMoveReadersReadOthersGetNothing) {
  CommandServerAccess access;
  access.operator_gid = gid("flop");
  access.read_only_gid = gid("flro");
  access.socket_gid = gid("flcn");
  const std::string path = temp_socket("peers");
  CommandServer server(path, 0660, ok_handler, {}, access);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_gid, gid("flcn"));
  EXPECT_EQ(st.st_mode & 0777, 0660U);

  const std::string both = "{\"cmd\":\"status\"}\n{\"cmd\":\"jog\"}\n";
  const auto lines = [](const std::string& text) {
    std::vector<nlohmann::json> out;
    std::size_t start = 0;
    for (std::size_t nl; (nl = text.find('\n', start)) != std::string::npos; start = nl + 1) {
      out.push_back(nlohmann::json::parse(text.substr(start, nl - start)));
    }
    return out;
  };
  const auto op = lines(as_user("flop", path, both, 2));
  ASSERT_EQ(op.size(), 2U);
  EXPECT_EQ(op[0]["ok"], true);
  EXPECT_EQ(op[1]["ok"], true);  // the operator may jog

  const uid_t reader = ::getpwnam(("flro" + tag_).c_str())->pw_uid;
  const auto ro = lines(as_user("flro", path, both, 2));
  ASSERT_EQ(ro.size(), 2U);
  EXPECT_EQ(ro[0]["ok"], true);
  EXPECT_EQ(ro[1]["ok"], false);
  EXPECT_EQ(ro[1]["error"], "permission denied: 'jog' needs the operator group (uid " +
                                std::to_string(reader) + " may only read status)");

  const uid_t nobody = ::getpwnam(("flno" + tag_).c_str())->pw_uid;
  const auto no = lines(as_user("flno", path, both, 2));
  ASSERT_EQ(no.size(), 2U);
  EXPECT_EQ(no[0]["error"], "permission denied: uid " + std::to_string(nobody) +
                                " is in neither the operator nor the read-only group");
  EXPECT_EQ(no[1]["ok"], false);
  EXPECT_EQ(server.requests_denied(), 3U);

  EXPECT_EQ(as_user("flout", path, both, 2), "connect failed");  // not in the socket's group
  EXPECT_EQ(server.requests_served(), 6U);
}

// A client that sees the socket file can connect: the file appears only once the socket
// listens (it once appeared at bind(), and a quick client was refused). A watcher connects the
// moment the path exists, fifty times over.
TEST(CommandServer, TheSocketFileAppearsOnlyWhenItListens) {
  const std::string path = temp_socket("appears");
  for (int round = 0; round < 50; ++round) {
    int refused = 0;
    bool seen = false;
    std::thread watcher([&] {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (::access(path.c_str(), F_OK) != 0) {
        if (std::chrono::steady_clock::now() > deadline) return;
      }
      seen = true;
      RawClient c(path);
      if (!c.connected()) ++refused;
    });
    {
      CommandServer server(path, 0600, ok_handler);
      watcher.join();  // it connects before the server goes (the file exists from here on)
    }
    ASSERT_TRUE(seen) << "round " << round;
    ASSERT_EQ(refused, 0) << "round " << round;
    EXPECT_NE(::access((path + ".new").c_str(), F_OK), 0);  // no staging file left
  }
}

TEST(CommandServer, RefusesToReplaceANonSocket) {
  const std::string path = temp_socket("file");
  { std::ofstream(path) << "precious"; }
  EXPECT_THROW(CommandServer(path, 0660, [](const nlohmann::json&) { return nlohmann::json{}; }),
               std::runtime_error);
  std::ifstream in(path);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");  // nothing lost
  ::unlink(path.c_str());
}

TEST(CommandServer, UnreachableSocketIsAClearError) {
  try {
    (void)send_request("/tmp/forklift-no-such.sock", {{"cmd", "status"}}, 0.5);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot reach forkliftd at /tmp/forklift-no-such.sock"),
              std::string::npos);
  }
}

// The service directory is a parameter, so both of its cases are tested on every machine
// (whether this one has /run/forkliftd or not).
TEST(CommandServer, DefaultPathFollowsTheEnvironment) {
  const std::string service = "/tmp/forklift-test-" + std::to_string(::getpid()) + "-run";
  const std::string absent = service + "-absent";
  ::setenv("FORKLIFTD_SOCKET", "/tmp/explicit.sock", 1);
  EXPECT_EQ(default_socket_path(SocketSide::kClient, service), "/tmp/explicit.sock");
  EXPECT_EQ(default_socket_path(SocketSide::kServer, service), "/tmp/explicit.sock");
  ::unsetenv("FORKLIFTD_SOCKET");

  ::setenv("XDG_RUNTIME_DIR", "/run/user/1234", 1);
  EXPECT_EQ(default_socket_path(SocketSide::kClient, absent), "/run/user/1234/forkliftd.sock");
  EXPECT_EQ(default_socket_path(SocketSide::kServer, absent), "/run/user/1234/forkliftd.sock");
  // The service's directory: the server uses it when it may write there, a client once the
  // socket exists.
  ASSERT_EQ(::mkdir(service.c_str(), 0700), 0);
  EXPECT_EQ(default_socket_path(SocketSide::kServer, service), service + "/forkliftd.sock");
  EXPECT_EQ(default_socket_path(SocketSide::kClient, service), "/run/user/1234/forkliftd.sock");
  { std::ofstream(service + "/forkliftd.sock") << ""; }
  EXPECT_EQ(default_socket_path(SocketSide::kClient, service), service + "/forkliftd.sock");
  ::unlink((service + "/forkliftd.sock").c_str());
  ::rmdir(service.c_str());

  ::unsetenv("XDG_RUNTIME_DIR");
  EXPECT_EQ(default_socket_path(SocketSide::kServer, absent),
            "/tmp/forkliftd-" + std::to_string(::getuid()) + "/forkliftd.sock");
  EXPECT_EQ(default_socket_path(SocketSide::kClient, absent),
            "/tmp/forkliftd-" + std::to_string(::getuid()) + "/forkliftd.sock");
}

// The packaged service's directory is 0750 and the group's: for anyone else the socket is
// hidden, and forkliftctl used to fall back to a private path and say "No such file or
// directory". It now names the service's socket and the reason.
TEST_F(PeerCredentials, AServiceSocketHiddenByItsDirectoryIsRefusedNotMissing) {
  const std::string dir = "/tmp/forklift-service-" + tag_;
  ASSERT_EQ(::mkdir(dir.c_str(), 0750), 0);
  ASSERT_EQ(::chown(dir.c_str(), 0, gid("flcn")), 0);
  const std::string path = dir + "/forkliftd.sock";
  // A listening socket without a server thread (the children below allocate).
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::chmod(path.c_str(), 0660), 0);
  ASSERT_EQ(::chown(path.c_str(), 0, gid("flcn")), 0);
  ASSERT_EQ(::listen(fd, 4), 0);
  ::unsetenv("FORKLIFTD_SOCKET");
  ::setenv("XDG_RUNTIME_DIR", "/run/user/4242", 1);
  const auto try_status = [&] {
    const std::string chosen = default_socket_path(SocketSide::kClient, dir);
    try {
      (void)send_request(chosen, {{"cmd", "status"}}, 0.2);
      return chosen + " | answered";
    } catch (const std::runtime_error& e) {
      return chosen + " | " + e.what();
    }
  };
  // A member of the directory's group reaches the socket (nothing answers: no server).
  EXPECT_EQ(as_user_run("flop", try_status), path + " | no answer from forkliftd at " + path);
  EXPECT_EQ(as_user_run("flout", try_status),
            path + " | cannot reach forkliftd at " + path +
                ": Permission denied (the packaged service lets members of group forkliftd in)");
  ::unsetenv("XDG_RUNTIME_DIR");
  ::close(fd);
  ::unlink(path.c_str());
  ::rmdir(dir.c_str());
}

}  // namespace
}  // namespace forklift::app
