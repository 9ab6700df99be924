#include "hal/linux/serial_stream.hpp"

#include <fcntl.h>
#include <termios.h>

#include <cerrno>

namespace forklift::hal {

namespace {

// termios knows only its fixed set of rates.
bool baud_to_speed(int baud, speed_t& out) {
  switch (baud) {
    case 9600:
      out = B9600;
      return true;
    case 19200:
      out = B19200;
      return true;
    case 38400:
      out = B38400;
      return true;
    case 57600:
      out = B57600;
      return true;
    case 115200:
      out = B115200;
      return true;
    case 230400:
      out = B230400;
      return true;
    case 460800:
      out = B460800;
      return true;
    case 500000:
      out = B500000;
      return true;
    case 921600:
      out = B921600;
      return true;
    case 1000000:
      out = B1000000;
      return true;
    default:
      return false;
  }
}

}  // namespace

Result<void> make_tty_raw(int fd, int baud) {
  speed_t speed = B0;
  if (baud != 0 && !baud_to_speed(baud, speed)) {
    return Error{ErrorCode::kInvalidArgument, EINVAL, "unsupported baud rate"};
  }
  termios tio{};
  if (tcgetattr(fd, &tio) != 0)
    return Error{ErrorCode::kIo, errno, "tcgetattr failed (not a tty?)"};
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  // Non-blocking reads that return what is there, even nothing.
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (baud != 0 && cfsetspeed(&tio, speed) != 0) {
    return Error{ErrorCode::kInvalidArgument, errno, "cfsetspeed failed"};
  }
  if (tcsetattr(fd, TCSANOW, &tio) != 0) return Error{ErrorCode::kIo, errno, "tcsetattr failed"};
  return ok();
}

Result<std::unique_ptr<SerialStream>> SerialStream::open(const std::string& path, int baud) {
  speed_t unused = B0;
  if (!baud_to_speed(baud, unused)) {
    return Error{ErrorCode::kInvalidArgument, EINVAL, "unsupported baud rate"};
  }
  UniqueFd fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!fd.valid()) {
    const int e = errno;
    if (e == ENOENT || e == ENODEV || e == ENXIO) {
      return Error{ErrorCode::kNotFound, e, "serial device not found"};
    }
    return Error{ErrorCode::kIo, e, "cannot open serial device"};
  }
  if (auto r = make_tty_raw(fd.get(), baud); !r) return r.error();
  (void)tcflush(fd.get(), TCIOFLUSH);
  return std::make_unique<SerialStream>(std::move(fd));
}

}  // namespace forklift::hal
