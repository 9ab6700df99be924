#pragma once
// TCP client connections and a listener (a Hokuyo UTM-30LX over Ethernet, the simulated one on
// 127.0.0.1). Streams are non-blocking with TCP_NODELAY: SCIP requests are small and latency
// matters more than packet count.
#include <cstdint>
#include <memory>
#include <string_view>

#include "hal/linux/fd_stream.hpp"

namespace forklift::hal {

class TcpStream final : public FdStream {
 public:
  // Resolves host (numeric first; a name goes through the resolver, which may block, so call
  // off the loop thread) and connects within timeout_s. ECONNREFUSED and friends come back as kIo
  // with the errno; running out of time as kTimeout.
  static Result<std::unique_ptr<TcpStream>> connect(std::string_view host, std::uint16_t port,
                                                    double timeout_s);

  // Adopts an already-connected socket (used by TcpListener::accept).
  explicit TcpStream(UniqueFd fd) : FdStream(std::move(fd), Kind::kSocket) {}
};

class TcpListener {
 public:
  // port 0 picks an ephemeral port; port() tells which.
  static Result<TcpListener> listen(std::string_view host, std::uint16_t port, int backlog = 16);

  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] int fd() const { return fd_.get(); }
  // Waits up to timeout_s for one connection (kTimeout when none came).
  Result<std::unique_ptr<TcpStream>> accept(double timeout_s);

 private:
  TcpListener(UniqueFd fd, std::uint16_t port) : fd_(std::move(fd)), port_(port) {}
  UniqueFd fd_;
  std::uint16_t port_ = 0;
};

}  // namespace forklift::hal
