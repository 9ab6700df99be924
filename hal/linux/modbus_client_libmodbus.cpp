#include "hal/linux/modbus_client_libmodbus.hpp"

#include <modbus/modbus.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <tuple>

#include "hal/utility/url_query.hpp"

namespace forklift::hal {

static_assert(kModbusErrnoBase == MODBUS_ENOBASE);
static_assert(kModbusErrnoBadCrc == EMBBADCRC);
static_assert(MODBUS_MAX_READ_REGISTERS == 125);

const char* modbus_exception_name(std::uint8_t code) {
  switch (code) {
    case MODBUS_EXCEPTION_ILLEGAL_FUNCTION:
      return "illegal function";
    case MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS:
      return "illegal data address";
    case MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE:
      return "illegal data value";
    case MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE:
      return "server device failure";
    case MODBUS_EXCEPTION_ACKNOWLEDGE:
      return "acknowledge";
    case MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY:
      return "server device busy";
    case MODBUS_EXCEPTION_NEGATIVE_ACKNOWLEDGE:
      return "negative acknowledge";
    case MODBUS_EXCEPTION_MEMORY_PARITY:
      return "memory parity error";
    case MODBUS_EXCEPTION_GATEWAY_PATH:
      return "gateway path unavailable";
    case MODBUS_EXCEPTION_GATEWAY_TARGET:
      return "gateway target failed to respond";
    default:
      return "unknown exception";
  }
}

namespace {

template <typename T>
bool parse_number(std::string_view text, T& out) {
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return !text.empty() && ec == std::errc{} && ptr == text.data() + text.size();
}

Result<void> apply_option(ModbusUrl& url, std::string_view key, std::string_view value) {
  const bool rtu = url.kind == ModbusUrl::Kind::kRtu;
  if (key == "timeout_ms") {
    int ms = 0;
    if (!parse_number(value, ms) || ms <= 0 || ms > 60000) {
      return invalid_argument("timeout_ms must be a whole number of milliseconds in 1..60000");
    }
    url.response_timeout_s = ms / 1000.0;
  } else if ((rtu && key == "slave") || (!rtu && key == "unit")) {
    int unit = 0;
    if (!parse_number(value, unit) || unit < (rtu ? 1 : 0) || unit > (rtu ? 247 : 255)) {
      return invalid_argument(rtu ? "slave must be an address in 1..247"
                                  : "unit must be an id in 0..255");
    }
    url.unit = unit;
  } else if (rtu && key == "baud") {
    if (!parse_number(value, url.baud) || url.baud <= 0) {
      return invalid_argument("baud must be a positive whole number, e.g. baud=19200");
    }
  } else if (rtu && key == "parity") {
    if (value != "N" && value != "E" && value != "O")
      return invalid_argument("parity must be N, E or O");
    url.parity = value.front();
  } else if (rtu && key == "data") {
    if (!parse_number(value, url.data_bits) || url.data_bits < 5 || url.data_bits > 8) {
      return invalid_argument("data must be 5, 6, 7 or 8 bits");
    }
  } else if (rtu && key == "stop") {
    if (!parse_number(value, url.stop_bits) || (url.stop_bits != 1 && url.stop_bits != 2)) {
      return invalid_argument("stop must be 1 or 2 bits");
    }
  } else {
    return invalid_argument(
        rtu ? "unknown modbus-rtu option: known are baud, slave, parity, data, stop, "
              "timeout_ms"
            : "unknown modbus-tcp option: known are unit and timeout_ms");
  }
  return ok();
}

}  // namespace

std::string ModbusUrl::to_string() const {
  const std::string timeout = "timeout_ms=" + std::to_string(std::lround(response_timeout_s * 1e3));
  if (kind == Kind::kRtu) {
    return "modbus-rtu://" + path + "?baud=" + std::to_string(baud) +
           "&slave=" + std::to_string(unit) + "&parity=" + std::string(1, parity) +
           "&data=" + std::to_string(data_bits) + "&stop=" + std::to_string(stop_bits) + "&" +
           timeout;
  }
  const bool v6 = host.find(':') != std::string::npos;
  return "modbus-tcp://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port) +
         "?unit=" + std::to_string(unit) + "&" + timeout;
}

Result<ModbusUrl> parse_modbus_url(std::string_view text) {
  const std::size_t sep = text.find("://");
  if (sep == std::string_view::npos) {
    return invalid_argument(
        "not a Modbus URL: expected modbus-rtu:///dev/ttyUSB0?... or modbus-tcp://HOST:502");
  }
  const std::string_view scheme = text.substr(0, sep);
  std::string_view rest = text.substr(sep + 3);
  std::string_view query;
  std::tie(rest, query) = split_url_query(rest);
  ModbusUrl url;
  if (scheme == "modbus-rtu") {
    url.kind = ModbusUrl::Kind::kRtu;
    if (rest.empty() || rest.front() != '/') {
      return invalid_argument(
          "modbus-rtu URL needs an absolute device path: modbus-rtu:///dev/ttyUSB0");
    }
    url.path = std::string(rest);
  } else if (scheme == "modbus-tcp") {
    url.kind = ModbusUrl::Kind::kTcp;
    if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
    std::string_view host = rest;
    std::string_view port;
    if (!rest.empty() && rest.front() == '[') {
      const std::size_t close = rest.find(']');
      if (close == std::string_view::npos)
        return invalid_argument("IPv6 address without its closing ']'");
      host = rest.substr(1, close - 1);
      const std::string_view after = rest.substr(close + 1);
      if (!after.empty()) {
        if (after.front() != ':')
          return invalid_argument("expected ':PORT' after the IPv6 address");
        port = after.substr(1);
        if (port.empty()) return invalid_argument("empty port after ':'");
      }
    } else if (const std::size_t colon = rest.rfind(':'); colon != std::string_view::npos) {
      host = rest.substr(0, colon);
      port = rest.substr(colon + 1);
      if (port.empty()) return invalid_argument("empty port after ':'");
    }
    if (host.empty())
      return invalid_argument("modbus-tcp URL without a host: expected modbus-tcp://HOST:502");
    url.host = std::string(host);
    if (!port.empty()) {
      int p = 0;
      if (!parse_number(port, p) || p < 1 || p > 65535)
        return invalid_argument("port must be in 1..65535");
      url.port = static_cast<std::uint16_t>(p);
    }
  } else {
    return invalid_argument("unknown Modbus scheme: expected modbus-rtu:// or modbus-tcp://");
  }
  if (auto r = for_each_url_option(query,
                                   [&url](std::string_view key, std::string_view value) {
                                     return apply_option(url, key, value);
                                   });
      !r.ok()) {
    return r.error();
  }
  return url;
}

Result<std::unique_ptr<LibmodbusClient>> LibmodbusClient::make(const ModbusUrl& url) {
  modbus_t* ctx = nullptr;
  if (url.kind == ModbusUrl::Kind::kRtu) {
    ctx = modbus_new_rtu(url.path.c_str(), url.baud, url.parity, url.data_bits, url.stop_bits);
  } else {
    ctx = modbus_new_tcp_pi(url.host.c_str(), std::to_string(url.port).c_str());
  }
  if (ctx == nullptr)
    return Error{ErrorCode::kInvalidArgument, errno, "libmodbus rejected the URL"};
  auto client = std::make_unique<LibmodbusClient>(Key{}, ctx, url);
  if (modbus_set_slave(ctx, url.unit) != 0) {
    return Error{ErrorCode::kInvalidArgument, errno, "libmodbus rejected the slave address"};
  }
  client->set_response_timeout(url.response_timeout_s);
  // After a bad or late frame, flush what is left on the line before the next request, so one
  // stale response cannot be taken for the answer to the next request.
  modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_PROTOCOL);
  return client;
}

Result<std::unique_ptr<LibmodbusClient>> LibmodbusClient::create(const ModbusUrl& url) {
  auto client = make(url);
  if (client.ok()) client.value()->connected_ = false;
  return client;
}

Result<std::unique_ptr<LibmodbusClient>> LibmodbusClient::connect(const ModbusUrl& url) {
  auto made = make(url);
  if (!made.ok()) return made.error();
  std::unique_ptr<LibmodbusClient> client = std::move(made).value();
  _modbus* ctx = client->ctx_;
  if (modbus_connect(ctx) != 0) {
    const int err = errno;
    return Error{err == ETIMEDOUT ? ErrorCode::kTimeout : ErrorCode::kIo, err,
                 url.kind == ModbusUrl::Kind::kRtu ? "cannot open the Modbus serial device"
                                                   : "cannot connect to the Modbus TCP server"};
  }
  return client;
}

LibmodbusClient::~LibmodbusClient() {
  modbus_close(ctx_);
  modbus_free(ctx_);
}

void LibmodbusClient::set_response_timeout(double seconds) {
  const double s = std::max(seconds, 1e-3);
  const auto whole = static_cast<std::uint32_t>(s);
  const auto micros = static_cast<std::uint32_t>(std::lround((s - whole) * 1e6));
  modbus_set_response_timeout(ctx_, whole + micros / 1000000u, micros % 1000000u);
  url_.response_timeout_s = s;
}

Error LibmodbusClient::fail(int err) {
  if (err == ETIMEDOUT) {
    ++counters_.timeouts;
    return Error{ErrorCode::kTimeout, err, "Modbus response timeout"};
  }
  if (err == EMBBADCRC) {
    ++counters_.crc_errors;
    return Error{ErrorCode::kMalformed, err, "Modbus response with a bad CRC"};
  }
  if (const std::uint8_t code = modbus_exception_code(Error{ErrorCode::kIo, err}); code != 0) {
    ++counters_.exceptions;
    counters_.last_exception = code;
    return Error{ErrorCode::kIo, err, modbus_exception_name(code)};
  }
  ++counters_.other_errors;
  switch (err) {
    case EMBBADDATA:
      return Error{ErrorCode::kMalformed, err, "Modbus response with bad data"};
    case EMBBADEXC:
      return Error{ErrorCode::kMalformed, err, "Modbus response with a bad exception"};
    case EMBUNKEXC:
      return Error{ErrorCode::kMalformed, err, "unknown Modbus exception code"};
    case EMBMDATA:
      return Error{ErrorCode::kInvalidArgument, err, "too many Modbus registers"};
    case EMBBADSLAVE:
      return Error{ErrorCode::kMalformed, err, "Modbus response from another slave"};
    default:
      break;
  }
  // Anything else is the link itself (reset connection, unplugged adapter): reconnect next time.
  modbus_close(ctx_);
  connected_ = false;
  return Error{ErrorCode::kDisconnected, err, "Modbus link lost"};
}

Result<void> LibmodbusClient::ensure_connected() {
  if (connected_) return ok();
  ++counters_.reconnects;
  if (modbus_connect(ctx_) != 0) {
    const int err = errno;
    return Error{ErrorCode::kDisconnected, err, "Modbus reconnect failed"};
  }
  connected_ = true;
  return ok();
}

template <typename Call>
Result<void> LibmodbusClient::request(Call&& call) {
  if (auto r = ensure_connected(); !r) return r;
  ++counters_.requests;
  if (call() < 0) return fail(errno);
  return ok();
}

Result<void> LibmodbusClient::read_input_registers(std::uint16_t address,
                                                   std::span<std::uint16_t> out) {
  if (out.empty() || out.size() > MODBUS_MAX_READ_REGISTERS) {
    return invalid_argument("a Modbus read takes 1..125 registers");
  }
  return request([&] {
    return modbus_read_input_registers(ctx_, address, static_cast<int>(out.size()), out.data());
  });
}

Result<void> LibmodbusClient::read_holding_registers(std::uint16_t address,
                                                     std::span<std::uint16_t> out) {
  if (out.empty() || out.size() > MODBUS_MAX_READ_REGISTERS) {
    return invalid_argument("a Modbus read takes 1..125 registers");
  }
  return request([&] {
    return modbus_read_registers(ctx_, address, static_cast<int>(out.size()), out.data());
  });
}

Result<void> LibmodbusClient::write_register(std::uint16_t address, std::uint16_t value) {
  return request([&] { return modbus_write_register(ctx_, address, value); });
}

}  // namespace forklift::hal
