#pragma once
// A Modbus master with libmodbus, over RTU or TCP, named by URL:
//
//   modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3&parity=N&data=8&stop=1&timeout_ms=100
//   modbus-tcp://HOST[:PORT]?unit=1&timeout_ms=100            (port 502 by default)
//
// Every call blocks for at most the response timeout (plus, after a lost connection, one
// reconnect bounded by the same timeout): use it from an I/O thread, never the loop. Errors are
// values (hal/modbus_errors.hpp says how to tell a timeout, a CRC error and an exception apart).
// Not thread-safe: one thread owns a client.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "hal/modbus_client.hpp"
#include "hal/modbus_errors.hpp"
#include "hal/result.hpp"

struct _modbus;  // libmodbus's modbus_t

namespace forklift::hal {

inline constexpr std::uint16_t kModbusTcpPort = 502;

struct ModbusUrl {
  enum class Kind : std::uint8_t { kRtu, kTcp };
  Kind kind = Kind::kTcp;
  std::string path;  // rtu: the serial device
  int baud = 19200;
  char parity = 'N';  // N, E or O
  int data_bits = 8;
  int stop_bits = 1;
  std::string host;  // tcp
  std::uint16_t port = kModbusTcpPort;
  int unit = 1;  // the slave address (rtu: 1..247; tcp: 0..255, 255 or 1 for most devices)
  double response_timeout_s = 0.1;

  [[nodiscard]] std::string to_string() const;  // canonical, every option spelled out
};

// Pure; the error's `what` says what is wrong in words an operator can act on.
Result<ModbusUrl> parse_modbus_url(std::string_view url);

struct ModbusCounters {
  std::uint64_t requests = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t exceptions = 0;
  std::uint64_t other_errors = 0;
  std::uint64_t reconnects = 0;
  std::uint8_t last_exception = 0;  // code of the last exception response, 0 if none yet
};

class LibmodbusClient final : public ModbusClient {
 public:
  // Creates the context and connects (opens the tty / the TCP connection within the timeout).
  static Result<std::unique_ptr<LibmodbusClient>> connect(const ModbusUrl& url);
  // Creates the context without connecting: the first request connects. For a daemon that must
  // start (and keep the mast inhibited) while the sensor is still unreachable.
  static Result<std::unique_ptr<LibmodbusClient>> create(const ModbusUrl& url);

  class Key {
    friend class LibmodbusClient;
    Key() = default;
  };
  LibmodbusClient(Key /*key*/, _modbus* ctx, const ModbusUrl& url) : ctx_(ctx), url_(url) {}
  ~LibmodbusClient() override;
  LibmodbusClient(const LibmodbusClient&) = delete;
  LibmodbusClient& operator=(const LibmodbusClient&) = delete;

  // At most 125 registers per call (the protocol's limit); kInvalidArgument beyond.
  Result<void> read_input_registers(std::uint16_t address, std::span<std::uint16_t> out) override;
  Result<void> read_holding_registers(std::uint16_t address, std::span<std::uint16_t> out) override;
  Result<void> write_register(std::uint16_t address, std::uint16_t value) override;

  void set_response_timeout(double seconds);
  [[nodiscard]] const ModbusCounters& counters() const { return counters_; }
  [[nodiscard]] const ModbusUrl& url() const { return url_; }

 private:
  template <typename Call>
  Result<void> request(Call&& call);
  Result<void> ensure_connected();
  Error fail(int err);
  static Result<std::unique_ptr<LibmodbusClient>> make(const ModbusUrl& url);

  _modbus* ctx_;
  ModbusUrl url_;
  bool connected_ = true;
  ModbusCounters counters_;
};

}  // namespace forklift::hal
