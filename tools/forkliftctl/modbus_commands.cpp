// forkliftctl modbus read: registers of a Modbus device (the mast/load sensor) on the bench,
// through the same libmodbus client the daemon uses.
#include <array>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "forkliftctl/commands.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"

namespace forkliftctl {

namespace {

struct ModbusRead {
  std::string url;
  int address = 0;
  int count = 1;
  bool input = false;
};

int modbus_read(const ModbusRead& o) {
  auto url = forklift::hal::parse_modbus_url(o.url);
  if (!url) {
    std::cerr << "forkliftctl: error: " << o.url << ": " << url.error().what << '\n';
    return 2;
  }
  auto client = forklift::hal::LibmodbusClient::connect(*url);
  if (!client) {
    std::cerr << "forkliftctl: error: " << url->to_string() << ": " << client.error().what << '\n';
    return 1;
  }
  std::vector<std::uint16_t> regs(static_cast<std::size_t>(o.count));
  const auto address = static_cast<std::uint16_t>(o.address);
  const auto r = o.input ? (*client)->read_input_registers(address, regs)
                         : (*client)->read_holding_registers(address, regs);
  if (!r) {
    std::cerr << "forkliftctl: error: reading " << (o.input ? "input" : "holding") << " registers "
              << o.address << ".." << o.address + o.count - 1 << ": " << r.error().what << '\n';
    return 1;
  }
  for (std::size_t i = 0; i < regs.size(); ++i) {
    std::array<char, 64> line{};
    std::snprintf(line.data(), line.size(), "%5zu  %5u  0x%04x  %6d", o.address + i, regs[i],
                  regs[i], static_cast<int>(static_cast<std::int16_t>(regs[i])));
    std::cout << line.data() << '\n';
  }
  return 0;
}

}  // namespace

void add_modbus_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* modbus = command_group(app, "modbus", "Modbus tools (libmodbus): the mast sensor");
  auto o = std::make_shared<ModbusRead>();
  auto* read = modbus->add_subcommand(
      "read", "read registers; prints address, unsigned, hex and signed value per register");
  read->add_option("--url", o->url,
                   "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3 or modbus-tcp://HOST:502?unit=1")
      ->required();
  read->add_option("--register", o->address, "first register address (0-based, on the wire)")
      ->required()
      ->check(CLI::Range(0, 65535));
  read->add_option("--count", o->count, "how many registers (1..125)")->check(CLI::Range(1, 125));
  read->add_flag("--input", o->input, "input registers (function 4) instead of holding (3)");
  registry.on(read, [o] {
    if (o->address + o->count > 65536) {
      std::cerr << "forkliftctl: error: --register + --count runs past register 65535\n";
      return 2;
    }
    return modbus_read(*o);
  });
}

}  // namespace forkliftctl
