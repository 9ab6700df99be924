#pragma once
// A Modbus master talking to one slave (the mast/load sensor module). libmodbus in hal/linux.
// Calls block for at most the configured response timeout: use them off the loop thread.
#include <cstdint>
#include <span>

#include "hal/result.hpp"

namespace forklift::hal {

class ModbusClient {
 public:
  virtual ~ModbusClient() = default;
  virtual Result<void> read_input_registers(std::uint16_t address, std::span<std::uint16_t> out) = 0;
  virtual Result<void> read_holding_registers(std::uint16_t address,
                                              std::span<std::uint16_t> out) = 0;
  virtual Result<void> write_register(std::uint16_t address, std::uint16_t value) = 0;
};

}  // namespace forklift::hal
