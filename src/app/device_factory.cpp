#include "app/device_factory.hpp"

#include <stdexcept>
#include <string>

#include "hal/linux/socketcan_bus.hpp"

namespace forklift::app {

Devices build_devices(const Config& config) {
  Devices devices;
  const std::string& url = config.vehicle.can;
  if (url == "sim:truck") {
    devices.sim = std::make_unique<SimWorld>(config);
    devices.vehicle_can = &devices.sim->vehicle_bus();
  } else if (url.rfind("socketcan:", 0) == 0) {
    const std::string iface = url.substr(std::string("socketcan:").size());
    auto bus = hal::SocketCanBus::open(iface);
    if (!bus.ok()) {
      throw std::runtime_error("cannot open " + url + ": " + bus.error().what + " (" +
                               to_string(bus.error().code) + ", errno " +
                               std::to_string(bus.error().sys_errno) + ")");
    }
    devices.owned_can = std::move(bus.value());
    devices.vehicle_can = devices.owned_can.get();
  } else {
    // load_config() admits only the URLs above; reaching here is a programming error.
    throw std::logic_error("unsupported vehicle CAN URL " + url);
  }
  return devices;
}

}  // namespace forklift::app
