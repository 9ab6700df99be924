#include "hal/linux/pty_pair.hpp"

#include <fcntl.h>
#include <stdlib.h>  // posix_openpt, grantpt, unlockpt, ptsname_r

#include <array>
#include <cerrno>

#include "hal/linux/fd_stream.hpp"
#include "hal/linux/serial_stream.hpp"

namespace forklift::hal {

Result<PtyPair> PtyPair::open() {
  UniqueFd master(posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!master.valid()) return Error{ErrorCode::kIo, errno, "posix_openpt failed"};
  if (grantpt(master.get()) != 0) return Error{ErrorCode::kIo, errno, "grantpt failed"};
  if (unlockpt(master.get()) != 0) return Error{ErrorCode::kIo, errno, "unlockpt failed"};
  std::array<char, 128> name{};
  if (ptsname_r(master.get(), name.data(), name.size()) != 0) {
    return Error{ErrorCode::kIo, errno, "ptsname_r failed"};
  }
  UniqueFd slave(::open(name.data(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!slave.valid()) return Error{ErrorCode::kIo, errno, "cannot open pty slave"};
  // Raw on both sides: no echo, no line discipline, 8-bit clean, as a USB CDC-ACM line is.
  if (auto r = make_tty_raw(slave.get(), 0); !r) return r.error();
  if (auto r = make_tty_raw(master.get(), 0); !r) return r.error();
  return PtyPair(std::move(master), std::move(slave), std::string(name.data()));
}

std::unique_ptr<ByteStream> PtyPair::take_master() {
  if (!master_.valid()) return nullptr;
  return std::make_unique<FdStream>(std::move(master_), FdStream::Kind::kTty);
}

}  // namespace forklift::hal
