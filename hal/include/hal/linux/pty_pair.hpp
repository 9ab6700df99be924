#pragma once
// A pseudo-terminal standing in for a serial device: the simulated device talks on the master, the
// driver opens slave_path() with SerialStream exactly as it would open /dev/ttyACM0.
//
// The pair keeps its own descriptor of the slave open for its lifetime, so the line exists like a
// device node whether or not a driver has it open: without that, the master sees EIO / POLLHUP
// while no driver is attached. Bytes the device writes meanwhile wait in the tty buffer (up to its
// limit, then writes return 0) and SerialStream::open flushes them.
#include <memory>
#include <string>

#include "hal/byte_stream.hpp"
#include "hal/linux/unique_fd.hpp"

namespace forklift::hal {

class PtyPair {
 public:
  static Result<PtyPair> open();

  [[nodiscard]] const std::string& slave_path() const { return slave_path_; }
  // The master end as a non-blocking ByteStream; nullptr after the first call.
  std::unique_ptr<ByteStream> take_master();

 private:
  PtyPair(UniqueFd master, UniqueFd slave, std::string path)
      : master_(std::move(master)), slave_(std::move(slave)), slave_path_(std::move(path)) {}
  UniqueFd master_;
  UniqueFd slave_;
  std::string slave_path_;
};

}  // namespace forklift::hal
