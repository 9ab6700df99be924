#pragma once
// How a failed Modbus call is told apart, whoever implements hal::ModbusClient: a Modbus
// exception response carries its code in Error::sys_errno as kModbusErrnoBase + code (libmodbus's
// own errno convention, checked against modbus.h in hal/linux), a CRC error sets
// kModbusErrnoBadCrc. The poller counts each kind separately.
#include <cstdint>

#include "hal/result.hpp"

namespace forklift::hal {

inline constexpr int kModbusErrnoBase = 112345678;                // MODBUS_ENOBASE
inline constexpr int kModbusErrnoBadCrc = kModbusErrnoBase + 12;  // EMBBADCRC

enum class ModbusFailure : std::uint8_t { kTimeout, kCrc, kException, kOther };

// The exception code (1..11) when `error` is an exception response, else 0.
constexpr std::uint8_t modbus_exception_code(const Error& error) {
  const int code = error.sys_errno - kModbusErrnoBase;
  return code >= 1 && code <= 11 ? static_cast<std::uint8_t>(code) : 0;
}

constexpr ModbusFailure classify_modbus_error(const Error& error) {
  if (error.code == ErrorCode::kTimeout) return ModbusFailure::kTimeout;
  if (error.sys_errno == kModbusErrnoBadCrc) return ModbusFailure::kCrc;
  if (modbus_exception_code(error) != 0) return ModbusFailure::kException;
  return ModbusFailure::kOther;
}

// Static text for an exception code ("illegal data address", ...).
const char* modbus_exception_name(std::uint8_t code);

}  // namespace forklift::hal
