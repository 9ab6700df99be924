#pragma once
// Turns the device URLs of the configuration into HAL objects (ARCHITECTURE.md): "sim:truck" ->
// the daemon's endpoint on the simulated world's fake bus; "socketcan:IFACE" -> SocketCAN. No
// other code knows whether a device is real or simulated.
#include <memory>

#include "app/config.hpp"
#include "app/sim_world.hpp"
#include "hal/can_bus.hpp"

namespace forklift::app {

struct Devices {
  std::unique_ptr<SimWorld> sim;           // present when any device is simulated
  std::unique_ptr<hal::CanBus> owned_can;  // a real bus opened for the vehicle
  hal::CanBus* vehicle_can = nullptr;      // what the vehicle link uses
};

// Throws std::runtime_error when a real device cannot be opened (with the reason).
Devices build_devices(const Config& config);

}  // namespace forklift::app
