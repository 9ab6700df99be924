#pragma once
// Turns the device URLs of the configuration into HAL objects (ARCHITECTURE.md): "sim:truck" ->
// the daemon's endpoint on the simulated world's fake bus; "socketcan:IFACE" -> SocketCAN;
// "sim:estop" etc. -> a line of the simulated world's fake GPIO chip, "gpiochip0:17" -> libgpiod;
// "sim:mast" -> libmodbus to the simulated sensor on loopback, "modbus-tcp://", "modbus-rtu://"
// -> libmodbus to the real one. No other code knows whether a device is real or simulated.
#include <memory>

#include "app/config.hpp"
#include "app/sim_world.hpp"
#include "hal/can_bus.hpp"
#include "hal/gpio_lines.hpp"
#include "hal/modbus_client.hpp"

namespace forklift::app {

// One GPIO line as the drivers take it: a set of lines and the index in it.
struct GpioLine {
  hal::GpioLines* lines = nullptr;  // nullptr: not fitted
  std::size_t index = 0;
};

struct Devices {
  std::unique_ptr<SimWorld> sim;                            // present when any device is simulated
  std::unique_ptr<hal::CanBus> owned_can;                   // a real bus opened for the vehicle
  hal::CanBus* vehicle_can = nullptr;                       // what the vehicle link uses
  std::vector<std::unique_ptr<hal::GpioLines>> owned_gpio;  // real lines, one request each
  GpioLine estop, relay, beacon, horn;
  std::unique_ptr<hal::ModbusClient> mast_sensor;  // nullptr: no mast sensor
  std::string mast_sensor_url;                     // what mast_sensor talks to
};

// Throws std::runtime_error when a real device cannot be opened (with the reason).
Devices build_devices(const Config& config);

}  // namespace forklift::app
