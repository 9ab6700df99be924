#include "app/command_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace forklift::app {

namespace {

constexpr std::size_t kMaxLine = 64 * 1024;  // a longer request is refused, not buffered forever

std::runtime_error sys_error(const std::string& what) {
  return std::runtime_error(what + ": " + std::strerror(errno));
}

sockaddr_un unix_address(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    throw std::runtime_error("socket path too long: " + path);
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

// Writes all of `text`, waiting for room; false when the peer went away.
bool write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::send(fd, text.data() + done, text.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd, POLLOUT, 0};
      ::poll(&p, 1, 1000);
    } else {
      return false;
    }
  }
  return true;
}

struct Client {
  int fd;
  std::string buffer;
};

}  // namespace

CommandServer::CommandServer(std::string path, std::uint32_t mode, Handler handler)
    : path_(std::move(path)), handler_(std::move(handler)) {
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      throw std::runtime_error("refusing to replace " + path_ + ": it exists and is not a socket");
    }
    ::unlink(path_.c_str());
  }
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) throw sys_error("socket(AF_UNIX)");
  const sockaddr_un addr = unix_address(path_);
  // The socket file is created with the umask applied; chmod right after sets the exact mode
  // before anybody is served (listen() comes after).
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const auto error = sys_error("bind " + path_);
    ::close(listen_fd_);
    throw error;
  }
  if (::chmod(path_.c_str(), static_cast<mode_t>(mode)) != 0 || ::listen(listen_fd_, 16) != 0) {
    const auto error = sys_error("listen " + path_);
    ::close(listen_fd_);
    ::unlink(path_.c_str());
    throw error;
  }
  if (::pipe2(wake_pipe_, O_CLOEXEC | O_NONBLOCK) != 0) {
    const auto error = sys_error("pipe");
    ::close(listen_fd_);
    ::unlink(path_.c_str());
    throw error;
  }
  thread_ = std::thread([this] { serve(); });
}

CommandServer::~CommandServer() {
  const char byte = 'x';
  (void)!::write(wake_pipe_[1], &byte, 1);
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  ::close(wake_pipe_[0]);
  ::close(wake_pipe_[1]);
  ::unlink(path_.c_str());
}

nlohmann::json CommandServer::answer(const std::string& line) {
  nlohmann::json request;
  try {
    request = nlohmann::json::parse(line);
  } catch (const nlohmann::json::parse_error& e) {
    return {{"ok", false}, {"error", std::string("request is not JSON: ") + e.what()}};
  }
  if (!request.is_object() || !request.contains("cmd") || !request["cmd"].is_string()) {
    return {{"ok", false}, {"error", "request needs a string field \"cmd\""}};
  }
  try {
    return handler_(request);
  } catch (const std::exception& e) {
    return {{"ok", false}, {"error", e.what()}};
  }
}

void CommandServer::serve() {
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  for (;;) {
    fds.clear();
    fds.push_back({wake_pipe_[0], POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    for (const Client& c : clients) fds.push_back({c.fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if (fds[0].revents != 0) break;
    if ((fds[1].revents & POLLIN) != 0) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd >= 0) clients.push_back({fd, {}});
    }
    for (std::size_t i = 2; i < fds.size(); ++i) {
      if (fds[i].revents == 0) continue;
      Client& client = clients[i - 2];
      char chunk[4096];
      const ssize_t n = ::recv(client.fd, chunk, sizeof(chunk), 0);
      bool keep = n > 0 || (n < 0 && (errno == EAGAIN || errno == EINTR));
      if (n > 0) client.buffer.append(chunk, static_cast<std::size_t>(n));
      std::size_t newline;
      while (keep && (newline = client.buffer.find('\n')) != std::string::npos) {
        const std::string line = client.buffer.substr(0, newline);
        client.buffer.erase(0, newline + 1);
        const std::string reply = answer(line).dump() + "\n";
        served_.fetch_add(1);
        keep = write_all(client.fd, reply);
      }
      if (client.buffer.size() > kMaxLine) {
        (void)write_all(client.fd, R"({"ok":false,"error":"request line too long"})"
                                   "\n");
        keep = false;
      }
      if (!keep) {
        ::close(client.fd);
        client.fd = -1;
      }
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
  }
  for (const Client& c : clients) ::close(c.fd);
}

nlohmann::json send_request(const std::string& path, const nlohmann::json& request,
                            double timeout_s) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw sys_error("socket(AF_UNIX)");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  const sockaddr_un addr = unix_address(path);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    throw sys_error("cannot reach forkliftd at " + path);
  }
  if (!write_all(fd, request.dump() + "\n")) throw sys_error("sending to " + path);
  std::string reply;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (reply.find('\n') == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) throw std::runtime_error("no answer from forkliftd at " + path);
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
    char chunk[4096];
    const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) throw std::runtime_error("forkliftd closed the connection at " + path);
    reply.append(chunk, static_cast<std::size_t>(n));
  }
  try {
    return nlohmann::json::parse(reply.substr(0, reply.find('\n')));
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(std::string("forkliftd answered with invalid JSON: ") + e.what());
  }
}

std::string default_socket_path(SocketSide side) {
  if (const char* env = std::getenv("FORKLIFTD_SOCKET"); env != nullptr && *env != '\0') {
    return env;
  }
  const bool service_dir = side == SocketSide::kServer
                               ? ::access("/run/forkliftd", W_OK) == 0
                               : ::access("/run/forkliftd/forkliftd.sock", F_OK) == 0;
  if (service_dir) return "/run/forkliftd/forkliftd.sock";
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg != nullptr && *xdg != '\0') {
    return std::string(xdg) + "/forkliftd.sock";
  }
  return "/tmp/forkliftd-" + std::to_string(::getuid()) + ".sock";
}

}  // namespace forklift::app
