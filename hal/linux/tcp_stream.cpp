#include "hal/linux/tcp_stream.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <string>

namespace forklift::hal {

namespace {

struct AddrInfoDeleter {
  void operator()(addrinfo* ai) const { freeaddrinfo(ai); }
};
using AddrInfoPtr = std::unique_ptr<addrinfo, AddrInfoDeleter>;

Result<AddrInfoPtr> resolve(std::string_view host, std::uint16_t port, bool passive) {
  const std::string host_str(host);
  const std::string port_str = std::to_string(port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV | (passive ? AI_PASSIVE : 0);
  addrinfo* out = nullptr;
  const char* node = host_str.empty() ? nullptr : host_str.c_str();
  const int rc = getaddrinfo(node, port_str.c_str(), &hints, &out);
  if (rc != 0 || out == nullptr) {
    return Error{ErrorCode::kNotFound, rc == EAI_SYSTEM ? errno : 0, "cannot resolve host"};
  }
  return AddrInfoPtr(out);
}

void set_nodelay(int fd) {
  const int one = 1;
  // Best effort: a failure costs latency, not correctness.
  (void)setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

}  // namespace

Result<std::unique_ptr<TcpStream>> TcpStream::connect(std::string_view host, std::uint16_t port,
                                                      double timeout_s) {
  auto resolved = resolve(host, port, false);
  if (!resolved) return resolved.error();
  Error last{ErrorCode::kIo, 0, "no address to connect to"};
  for (const addrinfo* ai = resolved->get(); ai != nullptr; ai = ai->ai_next) {
    UniqueFd fd(
        ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol));
    if (!fd.valid()) {
      last = Error{ErrorCode::kIo, errno, "socket() failed"};
      continue;
    }
    if (::connect(fd.get(), ai->ai_addr, ai->ai_addrlen) != 0) {
      if (errno != EINPROGRESS) {
        last = Error{ErrorCode::kIo, errno, "tcp connect failed"};
        continue;
      }
      auto ready = wait_fd(fd.get(), POLLOUT, timeout_s);
      if (!ready) return ready.error();
      if (!*ready) return Error{ErrorCode::kTimeout, ETIMEDOUT, "tcp connect timed out"};
      int so_error = 0;
      socklen_t len = sizeof so_error;
      if (getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &so_error, &len) != 0) {
        last = Error{ErrorCode::kIo, errno, "getsockopt(SO_ERROR) failed"};
        continue;
      }
      if (so_error != 0) {
        last = Error{ErrorCode::kIo, so_error, "tcp connect failed"};
        continue;
      }
    }
    set_nodelay(fd.get());
    return std::make_unique<TcpStream>(std::move(fd));
  }
  return last;
}

Result<TcpListener> TcpListener::listen(std::string_view host, std::uint16_t port, int backlog) {
  auto resolved = resolve(host, port, true);
  if (!resolved) return resolved.error();
  Error last{ErrorCode::kIo, 0, "no address to listen on"};
  for (const addrinfo* ai = resolved->get(); ai != nullptr; ai = ai->ai_next) {
    UniqueFd fd(
        ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol));
    if (!fd.valid()) {
      last = Error{ErrorCode::kIo, errno, "socket() failed"};
      continue;
    }
    const int one = 1;
    // A restarted simulator must be able to take its port back while old connections linger.
    (void)setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd.get(), ai->ai_addr, ai->ai_addrlen) != 0) {
      last = Error{ErrorCode::kIo, errno, "bind failed"};
      continue;
    }
    if (::listen(fd.get(), backlog) != 0) {
      last = Error{ErrorCode::kIo, errno, "listen failed"};
      continue;
    }
    sockaddr_storage bound{};
    socklen_t len = sizeof bound;
    if (getsockname(fd.get(), reinterpret_cast<sockaddr*>(&bound), &len) != 0) {
      last = Error{ErrorCode::kIo, errno, "getsockname failed"};
      continue;
    }
    std::uint16_t actual = 0;
    if (bound.ss_family == AF_INET) {
      actual = ntohs(reinterpret_cast<const sockaddr_in*>(&bound)->sin_port);
    } else if (bound.ss_family == AF_INET6) {
      actual = ntohs(reinterpret_cast<const sockaddr_in6*>(&bound)->sin6_port);
    }
    return TcpListener(std::move(fd), actual);
  }
  return last;
}

Result<std::unique_ptr<TcpStream>> TcpListener::accept(double timeout_s) {
  for (;;) {
    auto ready = wait_fd(fd_.get(), POLLIN, timeout_s);
    if (!ready) return ready.error();
    if (!*ready) return Error{ErrorCode::kTimeout, ETIMEDOUT, "no connection within the timeout"};
    UniqueFd fd(::accept4(fd_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (fd.valid()) {
      set_nodelay(fd.get());
      return std::make_unique<TcpStream>(std::move(fd));
    }
    // The client may have given up between poll and accept; wait again.
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNABORTED || errno == EINTR)
      continue;
    return Error{ErrorCode::kIo, errno, "accept failed"};
  }
}

}  // namespace forklift::hal
