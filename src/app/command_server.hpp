#pragma once
// The daemon's command server: a Unix stream socket speaking JSON lines. Each request line is one
// JSON object {"cmd": "...", ...}; each answer one JSON object {"ok": true, ...} or
// {"ok": false, "error": "..."}. Runs on its own thread; the handler it calls must not block on the
// loop (it reads the loop's latest status and queues commands through lock-free exchanges).
#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

namespace forklift::app {

class CommandServer {
 public:
  using Handler = std::function<nlohmann::json(const nlohmann::json& request)>;

  // Binds and listens at `path` (an existing socket file is replaced; a non-socket is an error)
  // with permission bits `mode`. Throws std::runtime_error with the reason on failure.
  CommandServer(std::string path, std::uint32_t mode, Handler handler);
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::uint64_t requests_served() const { return served_.load(); }

 private:
  void serve();
  nlohmann::json answer(const std::string& line);

  std::string path_;
  Handler handler_;
  int listen_fd_ = -1;
  int wake_pipe_[2] = {-1, -1};
  std::atomic<std::uint64_t> served_{0};
  std::thread thread_;
};

// Sends one request to the server at `path` and returns its answer (forkliftctl's side).
// Throws std::runtime_error when the socket cannot be reached or the answer is not JSON.
nlohmann::json send_request(const std::string& path, const nlohmann::json& request,
                            double timeout_s = 5.0);

// The socket path both sides agree on when the configuration says "auto" and no --socket is given:
// $FORKLIFTD_SOCKET; /run/forkliftd/forkliftd.sock (the systemd service: the server uses it when it
// may write /run/forkliftd, a client when the socket exists); $XDG_RUNTIME_DIR/forkliftd.sock;
// /tmp/forkliftd-UID.sock.
enum class SocketSide { kServer, kClient };
std::string default_socket_path(SocketSide side);

}  // namespace forklift::app
