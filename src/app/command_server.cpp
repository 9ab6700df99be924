#include "app/command_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace forklift::app {

namespace {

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
bool send_all(int fd, const std::string& text) {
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

// The peer's role from its credentials at connect time. Unknown credentials: no role.
std::pair<PeerRole, uid_t> identify_peer(int fd, const CommandServerAccess& access) {
  ucred cred{};
  socklen_t len = sizeof(cred);
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
    return {PeerRole::kNone, static_cast<uid_t>(-1)};
  }
  // Supplementary groups as they were when the peer connected (Linux 4.13).
  std::vector<gid_t> groups(64);
  socklen_t glen = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen) != 0 && errno == ERANGE) {
    groups.resize(glen / sizeof(gid_t));
    (void)::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen);
  }
  groups.resize(std::min<std::size_t>(groups.size(), glen / sizeof(gid_t)));
  return {peer_role(cred.uid, cred.gid, groups, access, ::geteuid()), cred.uid};
}

// The socket's directory: a directory, the server's user's or root's, writable by no one else.
void check_socket_directory(const std::string& socket_path) {
  const auto slash = socket_path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : socket_path.substr(0, slash + (slash == 0));
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) throw sys_error("socket directory " + dir);
  if (!S_ISDIR(st.st_mode))
    throw std::runtime_error("socket directory " + dir + " is not a directory");
  if (st.st_uid != ::geteuid() && st.st_uid != 0) {
    throw std::runtime_error("refusing to serve in " + dir + ": it belongs to uid " +
                             std::to_string(st.st_uid) +
                             "; put the socket in a directory only the daemon owns");
  }
  if ((st.st_mode & (S_IWGRP | S_IWOTH)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw std::runtime_error("refusing to serve in " + dir + ": others may write to it (mode " +
                             mode + "); put the socket in a directory only the daemon owns");
  }
}

// The reply as one line. A handler's strings may echo a request's bytes, which need not be UTF-8:
// invalid sequences are replaced, never thrown.
std::string reply_line(const nlohmann::json& reply) {
  return reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace

// One connection. Replies queue in `out` and are sent as the peer reads them: a peer that stops
// reading never blocks the others (the server never waits on one socket).
struct CommandServer::Client {
  int fd;
  PeerRole role;
  uid_t uid;
  std::string in;
  std::string out;
  std::chrono::steady_clock::time_point last_activity;  // a request read or a reply byte sent
  bool eof = false;  // the client has sent all it will (shut down its writing side)

  [[nodiscard]] bool has_request() const { return in.find('\n') != std::string::npos; }
};

PeerRole peer_role(uid_t uid, gid_t gid, std::span<const gid_t> groups,
                   const CommandServerAccess& access, uid_t server_uid) {
  if (uid == 0 || uid == server_uid) return PeerRole::kOperator;
  const auto member = [&](const std::optional<gid_t>& g) {
    return g && (gid == *g || std::find(groups.begin(), groups.end(), *g) != groups.end());
  };
  if (member(access.operator_gid)) return PeerRole::kOperator;
  if (member(access.read_only_gid)) return PeerRole::kReadOnly;
  return PeerRole::kNone;
}

CommandServer::CommandServer(std::string path, std::uint32_t mode, Handler handler,
                             CommandServerLimits limits, CommandServerAccess access)
    : path_(std::move(path)),
      handler_(std::move(handler)),
      limits_(limits),
      access_(std::move(access)) {
  check_socket_directory(path_);
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0 && !S_ISSOCK(st.st_mode)) {
    throw std::runtime_error("refusing to replace " + path_ + ": it exists and is not a socket");
  }
  // The socket is made under a staging name, given its group and mode, set listening, and only
  // then renamed into place: whoever sees the path can connect (a client that found the file
  // between bind() and listen() was refused, a race the process tests hit under load), and
  // nobody ever sees it with the umask's mode.
  const std::string staging = path_ + ".new";
  if (::lstat(staging.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      throw std::runtime_error("refusing to replace " + staging +
                               ": it exists and is not a socket");
    }
    ::unlink(staging.c_str());
  }
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) throw sys_error("socket(AF_UNIX)");
  const auto fail = [this, &staging](const std::string& what) {
    const auto error = sys_error(what);
    ::close(listen_fd_);
    ::unlink(staging.c_str());
    return error;
  };
  const sockaddr_un addr = unix_address(staging);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const auto error = sys_error("bind " + staging);
    ::close(listen_fd_);
    throw error;
  }
  if (access_.socket_gid &&
      ::chown(staging.c_str(), static_cast<uid_t>(-1), *access_.socket_gid) != 0) {
    throw fail("chgrp " + staging + " to gid " + std::to_string(*access_.socket_gid));
  }
  if (::chmod(staging.c_str(), static_cast<mode_t>(mode)) != 0) throw fail("chmod " + staging);
  if (::listen(listen_fd_, 64) != 0) throw fail("listen " + staging);
  if (::rename(staging.c_str(), path_.c_str()) != 0) throw fail("rename to " + path_);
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

nlohmann::json CommandServer::answer(const std::string& line, const Client& client) {
  nlohmann::json request;
  try {
    request = nlohmann::json::parse(line);
  } catch (const nlohmann::json::out_of_range& e) {
    // A number nlohmann cannot hold (1e400): the request, not the daemon, is at fault.
    return {{"ok", false},
            {"error", std::string("request has a number out of range: ") + e.what()}};
  } catch (const nlohmann::json::exception& e) {
    return {{"ok", false}, {"error", std::string("request is not JSON: ") + e.what()}};
  }
  if (!request.is_object() || !request.contains("cmd") || !request["cmd"].is_string()) {
    return {{"ok", false}, {"error", "request needs a string field \"cmd\""}};
  }
  const std::string& cmd = request["cmd"].get_ref<const std::string&>();
  if (client.role != PeerRole::kOperator) {
    const bool readable =
        client.role == PeerRole::kReadOnly &&
        std::find(access_.read_only_commands.begin(), access_.read_only_commands.end(), cmd) !=
            access_.read_only_commands.end();
    if (!readable) {
      denied_.fetch_add(1);
      return {{"ok", false},
              {"error", client.role == PeerRole::kReadOnly
                            ? "permission denied: '" + cmd + "' needs the operator group (uid " +
                                  std::to_string(client.uid) + " may only read status)"
                            : "permission denied: uid " + std::to_string(client.uid) +
                                  " is in neither the operator nor the read-only group"}};
    }
  }
  try {
    return handler_(request);
  } catch (const std::exception& e) {
    return {{"ok", false}, {"error", e.what()}};
  } catch (...) {
    return {{"ok", false}, {"error", "internal error answering the request"}};
  }
}

void CommandServer::serve() {
  using Clock = std::chrono::steady_clock;
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  clients.reserve(limits_.max_clients);
  Clock::time_point accept_paused_until{};
  for (;;) {
    const Clock::time_point now = Clock::now();
    // The nearest deadline bounds the wait: a stalled writer, an idle client, the accept pause.
    Clock::time_point wake = now + std::chrono::seconds(3600);
    fds.clear();
    fds.push_back({wake_pipe_[0], POLLIN, 0});
    const bool accepting = now >= accept_paused_until;
    fds.push_back({listen_fd_, static_cast<short>(accepting ? POLLIN : 0), 0});
    if (!accepting) wake = std::min(wake, accept_paused_until);
    for (const Client& c : clients) {
      // Nothing more is read from a client while its replies wait or its requests do: what it
      // holds of the server stays bounded.
      short events = 0;
      if (!c.out.empty()) events |= POLLOUT;
      if (c.out.empty() && !c.has_request() && !c.eof) events |= POLLIN;
      fds.push_back({c.fd, events, 0});
      wake = std::min(
          wake, c.last_activity + (c.out.empty() ? limits_.idle_timeout : limits_.write_deadline));
      if (c.has_request()) wake = now;  // answered in the next round, without waiting
    }
    const auto wait =
        std::chrono::ceil<std::chrono::milliseconds>(std::max(wake - now, Clock::duration{}));
    if (::poll(fds.data(), fds.size(), static_cast<int>(wait.count())) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if (fds[0].revents != 0) break;
    if ((fds[1].revents & POLLIN) != 0) accept_clients(clients, accept_paused_until);
    const Clock::time_point after = Clock::now();
    for (std::size_t i = 2; i < fds.size(); ++i) {
      Client& client = clients[i - 2];
      bool keep = true;
      if ((fds[i].revents & POLLOUT) != 0 || (fds[i].revents & (POLLERR | POLLHUP)) != 0) {
        keep = flush(client, after);
      }
      if (keep && (fds[i].revents & POLLIN) != 0) keep = receive(client, after);
      // One request per client and round: a client with many waiting is answered between the
      // others', not before them.
      if (keep && client.has_request()) keep = answer_next(client, after);
      if (keep && client.eof && client.out.empty() && !client.has_request()) keep = false;
      if (keep && client.out.empty() && !client.has_request() &&
          after - client.last_activity >= limits_.idle_timeout) {
        keep = false;  // idle: a connection is not held for ever
        idle_closed_.fetch_add(1);
      }
      if (keep && !client.out.empty() && after - client.last_activity >= limits_.write_deadline) {
        keep = false;  // it stopped reading its replies
        slow_closed_.fetch_add(1);
      }
      if (!keep) {
        ::close(client.fd);
        client.fd = -1;
      }
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
  }
  // Shutdown: whatever a client has not read is dropped, nobody is waited for.
  for (const Client& c : clients) ::close(c.fd);
}

void CommandServer::accept_clients(std::vector<Client>& clients,
                                   std::chrono::steady_clock::time_point& paused_until) {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) {
      if (errno == EAGAIN || errno == EINTR || errno == ECONNABORTED) return;
      // Out of descriptors or buffers: the connection stays in the backlog; retrying at once
      // would spin a core, so the listener rests a while.
      accept_failures_.fetch_add(1);
      paused_until = std::chrono::steady_clock::now() + limits_.accept_backoff;
      return;
    }
    if (clients.size() >= limits_.max_clients) {
      const std::string refusal =
          reply_line({{"ok", false},
                      {"error", "too many clients (" + std::to_string(limits_.max_clients) + ")"}});
      refused_clients_.fetch_add(1);  // counted before the peer can read why
      (void)::send(fd, refusal.data(), refusal.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      continue;
    }
    const auto [role, uid] = identify_peer(fd, access_);
    clients.push_back({fd, role, uid, {}, {}, std::chrono::steady_clock::now()});
  }
}

bool CommandServer::receive(Client& client, std::chrono::steady_clock::time_point now) {
  char chunk[4096];
  const ssize_t n = ::recv(client.fd, chunk, sizeof(chunk), 0);
  if (n < 0) return errno == EAGAIN || errno == EINTR;
  if (n == 0) {
    client.eof = true;  // what it sent before is still answered
    return true;
  }
  client.in.append(chunk, static_cast<std::size_t>(n));
  client.last_activity = now;
  if (!client.has_request() && client.in.size() > limits_.max_line_bytes) {
    client.out += reply_line({{"ok", false}, {"error", "request line too long"}});
    (void)flush(client, now);
    return false;
  }
  return true;
}

bool CommandServer::answer_next(Client& client, std::chrono::steady_clock::time_point now) {
  const std::size_t newline = client.in.find('\n');
  const std::string line = client.in.substr(0, newline);
  client.in.erase(0, newline + 1);
  client.out += reply_line(answer(line, client));
  served_.fetch_add(1);
  if (client.out.size() > limits_.max_queued_bytes) {
    slow_closed_.fetch_add(1);
    return false;  // asks faster than it reads
  }
  return flush(client, now);
}

bool CommandServer::flush(Client& client, std::chrono::steady_clock::time_point now) {
  while (!client.out.empty()) {
    const ssize_t n =
        ::send(client.fd, client.out.data(), client.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      client.out.erase(0, static_cast<std::size_t>(n));
      client.last_activity = now;
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      return true;  // the rest when it reads
    } else {
      return false;
    }
  }
  return true;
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
    const bool refused = errno == EACCES;
    auto error = sys_error("cannot reach forkliftd at " + path);
    if (!refused) throw error;
    throw std::runtime_error(std::string(error.what()) +
                             " (the packaged service lets members of group forkliftd in)");
  }
  if (!send_all(fd, request.dump() + "\n")) throw sys_error("sending to " + path);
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

std::string default_socket_path(SocketSide side, const std::string& service_dir) {
  if (const char* env = std::getenv("FORKLIFTD_SOCKET"); env != nullptr && *env != '\0') {
    return env;
  }
  const std::string service_socket = service_dir + "/forkliftd.sock";
  // A client takes the service's socket also when the directory hides it from this user
  // (EACCES): connecting then says "Permission denied", which is the truth, where falling back
  // to a private path said "No such file or directory".
  const bool in_service_dir = side == SocketSide::kServer
                                  ? ::access(service_dir.c_str(), W_OK) == 0
                                  : ::access(service_socket.c_str(), F_OK) == 0 || errno == EACCES;
  if (in_service_dir) return service_socket;
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg != nullptr && *xdg != '\0') {
    return std::string(xdg) + "/forkliftd.sock";
  }
  // A directory of its own: /tmp is everybody's (the server creates it, mode 0700).
  return private_socket_dir() + "/forkliftd.sock";
}

std::string private_socket_dir() {
  return "/tmp/forkliftd-" + std::to_string(::getuid());
}

}  // namespace forklift::app
