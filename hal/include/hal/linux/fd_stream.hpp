#pragma once
// A ByteStream over a non-blocking file descriptor. The two flavours differ only in how the kernel
// says "the peer is gone": a socket reads 0 bytes at end of stream, a tty (VMIN=0, VTIME=0) reads 0
// when nothing is there and fails with EIO once the line hung up (USB unplugged, pty peer closed).
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/byte_stream.hpp"
#include "hal/linux/unique_fd.hpp"

namespace forklift::hal {

class FdStream : public ByteStream {
 public:
  enum class Kind : std::uint8_t { kSocket, kTty };

  FdStream(UniqueFd fd, Kind kind) : fd_(std::move(fd)), kind_(kind) {}

  Result<std::size_t> read(std::span<std::uint8_t> buf) override;
  Result<std::size_t> write(std::span<const std::uint8_t> bytes) override;
  Result<bool> wait_readable(double timeout_s) override;
  [[nodiscard]] bool is_open() const override { return fd_.valid(); }
  void close() override { fd_.reset(); }

  [[nodiscard]] int fd() const { return fd_.get(); }

 private:
  UniqueFd fd_;
  Kind kind_;
};

// Waits for `events` (POLLIN / POLLOUT) on fd for up to timeout_s (restarted after signals with the
// remaining time). Ok(true) = ready, or hung up / in error (the next read or write says which).
Result<bool> wait_fd(int fd, short events, double timeout_s);

}  // namespace forklift::hal
