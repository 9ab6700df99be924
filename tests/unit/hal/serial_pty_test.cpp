#include <gtest/gtest.h>
#include <termios.h>

#include <array>
#include <string>

#include "bytes_of.hpp"
#include "hal/linux/pty_pair.hpp"
#include "hal/linux/serial_stream.hpp"

namespace forklift::hal {
namespace {

using testing::bytes_of;

std::string read_exactly(ByteStream& s, std::size_t want) {
  std::string out;
  std::array<std::uint8_t, 256> buf{};
  while (out.size() < want) {
    auto ready = s.wait_readable(2.0);
    if (!ready || !*ready) break;
    auto n = s.read(buf);
    if (!n) break;
    out.append(reinterpret_cast<const char*>(buf.data()), *n);
  }
  return out;
}

TEST(PtyPair, SerialStreamOnTheSlaveTalksToTheMasterBothWays) {
  auto pty = PtyPair::open();
  ASSERT_TRUE(pty.ok());
  EXPECT_EQ(pty->slave_path().rfind("/dev/pts/", 0), 0U) << pty->slave_path();
  auto master = pty->take_master();
  ASSERT_NE(master, nullptr);
  EXPECT_EQ(pty->take_master(), nullptr);

  auto serial = SerialStream::open(pty->slave_path(), 115200);
  ASSERT_TRUE(serial.ok());

  // Raw mode matters: "\n" must not become "\r\n", and no echo must come back.
  const std::string request = "MD0044072501000\n";
  ASSERT_EQ((*serial)->write(bytes_of(request)).value(), request.size());
  EXPECT_EQ(read_exactly(*master, request.size()), request);

  std::string reply = "MD0044072501000\n99b\n";
  reply.push_back('\0');
  reply.push_back('\x7f');
  reply.push_back('\x03');  // ^C would be a signal on a cooked tty
  ASSERT_EQ(master->write(bytes_of(reply)).value(), reply.size());
  EXPECT_EQ(read_exactly(**serial, reply.size()), reply);

  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ((*serial)->read(buf).value(), 0U) << "no echo of our own request";
  EXPECT_EQ(master->read(buf).value(), 0U);
}

TEST(PtyPair, StaleBytesAreFlushedWhenTheSerialStreamOpens) {
  auto pty = PtyPair::open();
  ASSERT_TRUE(pty.ok());
  auto master = pty->take_master();
  ASSERT_EQ(master->write(bytes_of("stale")).value(), 5U);
  auto serial = SerialStream::open(pty->slave_path(), 19200);
  ASSERT_TRUE(serial.ok());
  ASSERT_EQ(master->write(bytes_of("fresh")).value(), 5U);
  EXPECT_EQ(read_exactly(**serial, 5), "fresh");
}

TEST(PtyPair, MasterSeesDisconnectedOnceThePairAndTheDriverAreGone) {
  std::unique_ptr<ByteStream> master;
  {
    auto pty = PtyPair::open();
    ASSERT_TRUE(pty.ok());
    master = pty->take_master();
  }
  std::array<std::uint8_t, 8> buf{};
  auto r = master->read(buf);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDisconnected);
}

TEST(SerialStream, AppliesRawModeAndTheBaudRate) {
  auto pty = PtyPair::open();
  ASSERT_TRUE(pty.ok());
  auto serial = SerialStream::open(pty->slave_path(), 38400);
  ASSERT_TRUE(serial.ok());
  termios tio{};
  ASSERT_EQ(tcgetattr((*serial)->fd(), &tio), 0);
  EXPECT_EQ(cfgetospeed(&tio), B38400);
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO | ISIG), 0U);
  EXPECT_NE(tio.c_cflag & CLOCAL, 0U);
  EXPECT_NE(tio.c_cflag & CREAD, 0U);
  EXPECT_EQ(tio.c_cc[VMIN], 0);
  EXPECT_EQ(tio.c_cc[VTIME], 0);
}

TEST(SerialStream, RejectsAnUnknownBaudRate) {
  auto pty = PtyPair::open();
  ASSERT_TRUE(pty.ok());
  auto r = SerialStream::open(pty->slave_path(), 12345);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(SerialStream, MissingDeviceIsNotFound) {
  auto r = SerialStream::open("/dev/ttyDOES_NOT_EXIST", 115200);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

TEST(SerialStream, NonTtyIsAnIoError) {
  auto r = SerialStream::open("/dev/null", 115200);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_EQ(r.error().sys_errno, ENOTTY);
}

}  // namespace
}  // namespace forklift::hal
