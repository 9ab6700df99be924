#include "hal/linux/fd_stream.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <ctime>

namespace forklift::hal {

void UniqueFd::reset(int fd) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

namespace {

double monotonic_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

timespec to_timespec(double s) {
  if (s < 0.0) s = 0.0;
  const double whole = std::floor(s);
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(whole);
  ts.tv_nsec = static_cast<long>((s - whole) * 1e9);
  return ts;
}

bool is_disconnect_errno(int e) {
  return e == ECONNRESET || e == EPIPE || e == ENOTCONN;
}

}  // namespace

Result<bool> wait_fd(int fd, short events, double timeout_s) {
  if (fd < 0) return Error{ErrorCode::kDisconnected, EBADF, "stream is closed"};
  const double deadline = monotonic_s() + timeout_s;
  for (;;) {
    pollfd p{fd, events, 0};
    const timespec ts = to_timespec(deadline - monotonic_s());
    const int n = ::ppoll(&p, 1, &ts, nullptr);
    if (n > 0) return true;
    if (n == 0) return false;
    if (errno != EINTR) return Error{ErrorCode::kIo, errno, "poll failed"};
  }
}

Result<std::size_t> FdStream::read(std::span<std::uint8_t> buf) {
  if (!fd_.valid()) return Error{ErrorCode::kDisconnected, EBADF, "stream is closed"};
  if (buf.empty()) return std::size_t{0};
  for (;;) {
    const ssize_t n = kind_ == Kind::kSocket
                          ? ::recv(fd_.get(), buf.data(), buf.size(), MSG_DONTWAIT)
                          : ::read(fd_.get(), buf.data(), buf.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n == 0) {
      if (kind_ == Kind::kSocket)
        return Error{ErrorCode::kDisconnected, 0, "peer closed the connection"};
      return std::size_t{0};  // tty with VMIN=0: nothing there
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return std::size_t{0};
    if (is_disconnect_errno(errno))
      return Error{ErrorCode::kDisconnected, errno, "connection reset"};
    if (kind_ == Kind::kTty && errno == EIO)
      return Error{ErrorCode::kDisconnected, EIO, "tty hung up"};
    return Error{ErrorCode::kIo, errno, "read failed"};
  }
}

Result<std::size_t> FdStream::write(std::span<const std::uint8_t> bytes) {
  if (!fd_.valid()) return Error{ErrorCode::kDisconnected, EBADF, "stream is closed"};
  if (bytes.empty()) return std::size_t{0};
  for (;;) {
    // MSG_NOSIGNAL: a peer that closed must give EPIPE, not kill the daemon with SIGPIPE.
    const ssize_t n = kind_ == Kind::kSocket ? ::send(fd_.get(), bytes.data(), bytes.size(),
                                                      MSG_DONTWAIT | MSG_NOSIGNAL)
                                             : ::write(fd_.get(), bytes.data(), bytes.size());
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return std::size_t{0};
    if (is_disconnect_errno(errno))
      return Error{ErrorCode::kDisconnected, errno, "connection reset"};
    if (kind_ == Kind::kTty && errno == EIO)
      return Error{ErrorCode::kDisconnected, EIO, "tty hung up"};
    return Error{ErrorCode::kIo, errno, "write failed"};
  }
}

Result<bool> FdStream::wait_readable(double timeout_s) {
  return wait_fd(fd_.get(), POLLIN, timeout_s);
}

}  // namespace forklift::hal
