#pragma once
// A bidirectional byte stream: TCP connection, serial tty, pty, or an in-memory pair. Reads and
// writes never block; a caller that may wait uses wait_readable() off the loop thread.
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/result.hpp"

namespace forklift::hal {

class ByteStream {
 public:
  virtual ~ByteStream() = default;

  // Reads what is available, up to buf.size(). Ok(0) means nothing available now;
  // kDisconnected means the peer is gone for good (reopen through the owner).
  virtual Result<std::size_t> read(std::span<std::uint8_t> buf) = 0;
  // Writes what fits now; may write fewer bytes than given.
  virtual Result<std::size_t> write(std::span<const std::uint8_t> bytes) = 0;
  // Waits until readable or the timeout passes; Ok(true) = readable.
  virtual Result<bool> wait_readable(double timeout_s) = 0;
  [[nodiscard]] virtual bool is_open() const = 0;
  virtual void close() = 0;
};

}  // namespace forklift::hal
