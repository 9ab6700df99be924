#pragma once
// The daemon's command server: a Unix stream socket speaking JSON lines. Each request line is one
// JSON object {"cmd": "...", ...}; each answer one JSON object {"ok": true, ...} or
// {"ok": false, "error": "..."}. Runs on its own thread; the handler it calls must not block on the
// loop (it reads the loop's latest status and queues commands through lock-free exchanges).
#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace forklift::app {

// What one client may hold of the server (docs/command-protocol.md).
struct CommandServerLimits {
  std::size_t max_clients = 16;                    // more are answered with an error and closed
  std::size_t max_line_bytes = 64 * 1024;          // a longer request line closes the connection
  std::size_t max_queued_bytes = 1024 * 1024;      // replies not yet read by the client
  std::chrono::milliseconds write_deadline{2000};  // replies waiting, none read for this long
  std::chrono::milliseconds idle_timeout{300000};  // no request and nothing to send
  std::chrono::milliseconds accept_backoff{100};   // after accept failed (EMFILE, ENFILE, ...)
};

// Who may do what, from the peer's credentials (SO_PEERCRED, SO_PEERGROUPS at connect).
enum class PeerRole { kNone, kReadOnly, kOperator };

struct CommandServerAccess {
  std::optional<gid_t> operator_gid;   // members command everything
  std::optional<gid_t> read_only_gid;  // members send read_only_commands only
  std::optional<gid_t> socket_gid;     // the socket file's group (who may connect at all)
  std::vector<std::string> read_only_commands{"status"};
};

// Root and the server's own user operate; then the operator group, then the read-only group
// (primary or supplementary).
PeerRole peer_role(uid_t uid, gid_t gid, std::span<const gid_t> groups,
                   const CommandServerAccess& access, uid_t server_uid);

class CommandServer {
 public:
  using Handler = std::function<nlohmann::json(const nlohmann::json& request)>;

  // Binds and listens at `path` (an existing socket file is replaced; a non-socket is an error)
  // with permission bits `mode` and the group access.socket_gid. The directory must be the
  // server's user's (or root's) and writable by nobody else: a socket anyone may replace is not
  // the daemon's. Throws std::runtime_error with the reason on failure.
  CommandServer(std::string path, std::uint32_t mode, Handler handler,
                CommandServerLimits limits = {}, CommandServerAccess access = {});
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::uint64_t requests_served() const { return served_.load(); }
  // Connections the server closed: the client stopped reading (or asked faster than it read),
  // stayed idle, or came when max_clients were connected; accept() failures (each followed by a
  // pause of accept_backoff).
  [[nodiscard]] std::uint64_t slow_clients_closed() const { return slow_closed_.load(); }
  [[nodiscard]] std::uint64_t idle_clients_closed() const { return idle_closed_.load(); }
  [[nodiscard]] std::uint64_t clients_refused() const { return refused_clients_.load(); }
  [[nodiscard]] std::uint64_t accept_failures() const { return accept_failures_.load(); }
  [[nodiscard]] std::uint64_t requests_denied() const { return denied_.load(); }

 private:
  struct Client;
  void serve();
  void accept_clients(std::vector<Client>& clients,
                      std::chrono::steady_clock::time_point& paused_until);
  // Reads what the client sent (false: close it).
  bool receive(Client& client, std::chrono::steady_clock::time_point now);
  // Answers the oldest request the client has waiting and sends what it can (false: close it).
  bool answer_next(Client& client, std::chrono::steady_clock::time_point now);
  static bool flush(Client& client, std::chrono::steady_clock::time_point now);
  nlohmann::json answer(const std::string& line, const Client& client);

  std::string path_;
  Handler handler_;
  int listen_fd_ = -1;
  int wake_pipe_[2] = {-1, -1};
  CommandServerLimits limits_;
  CommandServerAccess access_;
  std::atomic<std::uint64_t> served_{0};
  std::atomic<std::uint64_t> slow_closed_{0};
  std::atomic<std::uint64_t> idle_closed_{0};
  std::atomic<std::uint64_t> refused_clients_{0};
  std::atomic<std::uint64_t> accept_failures_{0};
  std::atomic<std::uint64_t> denied_{0};
  std::thread thread_;
};

// Sends one request to the server at `path` and returns its answer (forkliftctl's side).
// Throws std::runtime_error when the socket cannot be reached or the answer is not JSON.
nlohmann::json send_request(const std::string& path, const nlohmann::json& request,
                            double timeout_s = 5.0);

// The socket path both sides agree on when the configuration says "auto" and no --socket is given:
// $FORKLIFTD_SOCKET; /run/forkliftd/forkliftd.sock (the systemd service: the server uses it when it
// may write /run/forkliftd, a client when the socket exists); $XDG_RUNTIME_DIR/forkliftd.sock;
// /tmp/forkliftd-UID/forkliftd.sock.
enum class SocketSide { kServer, kClient };
std::string default_socket_path(SocketSide side, const std::string& service_dir = "/run/forkliftd");
// The last fallback's directory, /tmp/forkliftd-UID: the daemon creates it (0700) when missing.
std::string private_socket_dir();

}  // namespace forklift::app
