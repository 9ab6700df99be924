#pragma once
// A serial tty in raw mode (a Hokuyo on /dev/ttyACM0, or the slave of a PtyPair in simulation).
#include <memory>
#include <string>

#include "hal/linux/fd_stream.hpp"

namespace forklift::hal {

class SerialStream final : public FdStream {
 public:
  // Opens path non-blocking without becoming its controlling terminal, sets raw 8N1 at `baud`
  // (kInvalidArgument for a rate termios does not know) and flushes whatever the line had queued
  // before we came, as the device's earlier output is stale.
  static Result<std::unique_ptr<SerialStream>> open(const std::string& path, int baud);

  explicit SerialStream(UniqueFd fd) : FdStream(std::move(fd), Kind::kTty) {}
};

// Sets fd to raw mode (cfmakeraw, CLOCAL|CREAD, VMIN=0/VTIME=0) at baud; baud 0 keeps the speed.
Result<void> make_tty_raw(int fd, int baud);

}  // namespace forklift::hal
