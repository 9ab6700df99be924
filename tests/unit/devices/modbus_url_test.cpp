#include <gtest/gtest.h>

#include <array>
#include <string_view>

#include "hal/linux/modbus_client_libmodbus.hpp"
#include "hal/modbus_errors.hpp"

namespace forklift::hal {
namespace {

TEST(ModbusUrl, RtuWithEveryOption) {
  auto url = parse_modbus_url(
      "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3&parity=E&data=8&stop=2&timeout_ms=250");
  ASSERT_TRUE(url.ok());
  EXPECT_EQ(url->kind, ModbusUrl::Kind::kRtu);
  EXPECT_EQ(url->path, "/dev/ttyUSB0");
  EXPECT_EQ(url->baud, 19200);
  EXPECT_EQ(url->unit, 3);
  EXPECT_EQ(url->parity, 'E');
  EXPECT_EQ(url->data_bits, 8);
  EXPECT_EQ(url->stop_bits, 2);
  EXPECT_DOUBLE_EQ(url->response_timeout_s, 0.25);
  EXPECT_EQ(url->to_string(),
            "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3&parity=E&data=8&stop=2&timeout_ms=250");
}

TEST(ModbusUrl, RtuDefaults) {
  auto url = parse_modbus_url("modbus-rtu:///dev/ttyS1");
  ASSERT_TRUE(url.ok());
  EXPECT_EQ(url->to_string(),
            "modbus-rtu:///dev/ttyS1?baud=19200&slave=1&parity=N&data=8&stop=1&timeout_ms=100");
}

TEST(ModbusUrl, Tcp) {
  auto url = parse_modbus_url("modbus-tcp://10.0.0.7:1502?unit=9");
  ASSERT_TRUE(url.ok());
  EXPECT_EQ(url->kind, ModbusUrl::Kind::kTcp);
  EXPECT_EQ(url->host, "10.0.0.7");
  EXPECT_EQ(url->port, 1502);
  EXPECT_EQ(url->unit, 9);
  auto plain = parse_modbus_url("modbus-tcp://sensor.local");
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->port, kModbusTcpPort);
  EXPECT_EQ(plain->to_string(), "modbus-tcp://sensor.local:502?unit=1&timeout_ms=100");
  auto v6 = parse_modbus_url("modbus-tcp://[::1]:5020?unit=0");
  ASSERT_TRUE(v6.ok());
  EXPECT_EQ(v6->host, "::1");
  EXPECT_EQ(v6->to_string(), "modbus-tcp://[::1]:5020?unit=0&timeout_ms=100");
}

struct BadModbusUrl {
  std::string_view url;
  std::string_view message;
};

TEST(ModbusUrl, ErrorsSayWhatIsWrong) {
  const std::array<BadModbusUrl, 12> cases{{
      {"/dev/ttyUSB0",
       "not a Modbus URL: expected modbus-rtu:///dev/ttyUSB0?... or "
       "modbus-tcp://HOST:502"},
      {"modbus-udp://x", "unknown Modbus scheme: expected modbus-rtu:// or modbus-tcp://"},
      {"modbus-rtu://ttyUSB0",
       "modbus-rtu URL needs an absolute device path: modbus-rtu:///dev/ttyUSB0"},
      {"modbus-rtu:///dev/x?slave=0", "slave must be an address in 1..247"},
      {"modbus-rtu:///dev/x?slave=248", "slave must be an address in 1..247"},
      {"modbus-rtu:///dev/x?parity=X", "parity must be N, E or O"},
      {"modbus-rtu:///dev/x?stop=3", "stop must be 1 or 2 bits"},
      {"modbus-rtu:///dev/x?unit=3",
       "unknown modbus-rtu option: known are baud, slave, parity, data, stop, timeout_ms"},
      {"modbus-tcp://h?slave=3", "unknown modbus-tcp option: known are unit and timeout_ms"},
      {"modbus-tcp://h:0", "port must be in 1..65535"},
      {"modbus-tcp://:502", "modbus-tcp URL without a host: expected modbus-tcp://HOST:502"},
      {"modbus-tcp://h?timeout_ms=0",
       "timeout_ms must be a whole number of milliseconds in 1..60000"},
  }};
  for (const BadModbusUrl& c : cases) {
    auto url = parse_modbus_url(c.url);
    ASSERT_FALSE(url.ok()) << c.url;
    EXPECT_EQ(url.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(std::string_view(url.error().what), c.message) << c.url;
  }
}

TEST(ModbusErrors, ClassifiesByErrno) {
  EXPECT_EQ(classify_modbus_error(Error{ErrorCode::kTimeout, 110, ""}), ModbusFailure::kTimeout);
  EXPECT_EQ(classify_modbus_error(Error{ErrorCode::kMalformed, kModbusErrnoBadCrc, ""}),
            ModbusFailure::kCrc);
  const Error exception{ErrorCode::kIo, kModbusErrnoBase + 2, ""};
  EXPECT_EQ(classify_modbus_error(exception), ModbusFailure::kException);
  EXPECT_EQ(modbus_exception_code(exception), 2);
  EXPECT_STREQ(modbus_exception_name(2), "illegal data address");
  EXPECT_EQ(classify_modbus_error(Error{ErrorCode::kIo, 104, ""}), ModbusFailure::kOther);
  EXPECT_EQ(modbus_exception_code(Error{ErrorCode::kIo, 104, ""}), 0);
}

TEST(LibmodbusClient, ConnectRefusedIsAnIoError) {
  // Port 1 on loopback: nothing listens there on a test machine.
  auto url = parse_modbus_url("modbus-tcp://127.0.0.1:1?timeout_ms=200");
  ASSERT_TRUE(url.ok());
  auto client = LibmodbusClient::connect(*url);
  ASSERT_FALSE(client.ok());
  EXPECT_EQ(client.error().code, ErrorCode::kIo);
  EXPECT_STREQ(client.error().what, "cannot connect to the Modbus TCP server");
}

TEST(LibmodbusClient, MissingSerialDevice) {
  auto url = parse_modbus_url("modbus-rtu:///dev/no-such-tty-for-modbus");
  ASSERT_TRUE(url.ok());
  auto client = LibmodbusClient::connect(*url);
  ASSERT_FALSE(client.ok());
  EXPECT_STREQ(client.error().what, "cannot open the Modbus serial device");
}

}  // namespace
}  // namespace forklift::hal
