#include "app/command_server.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>

namespace forklift::app {
namespace {

std::string temp_socket(const char* name) {
  return "/tmp/forklift-test-" + std::to_string(::getpid()) + "-" + name + ".sock";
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

TEST(CommandServer, DefaultPathFollowsTheEnvironment) {
  ::setenv("FORKLIFTD_SOCKET", "/tmp/explicit.sock", 1);
  EXPECT_EQ(default_socket_path(SocketSide::kClient), "/tmp/explicit.sock");
  ::unsetenv("FORKLIFTD_SOCKET");
  ::setenv("XDG_RUNTIME_DIR", "/run/user/1234", 1);
  if (::access("/run/forkliftd", F_OK) != 0) {
    EXPECT_EQ(default_socket_path(SocketSide::kClient), "/run/user/1234/forkliftd.sock");
  }
  ::unsetenv("XDG_RUNTIME_DIR");
  if (::access("/run/forkliftd", F_OK) != 0) {
    EXPECT_EQ(default_socket_path(SocketSide::kServer),
              "/tmp/forkliftd-" + std::to_string(::getuid()) + ".sock");
  }
}

}  // namespace
}  // namespace forklift::app
