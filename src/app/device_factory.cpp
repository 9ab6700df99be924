#include "app/device_factory.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "estop/safety_outputs.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"
#include "hal/linux/socketcan_bus.hpp"

namespace forklift::app {

namespace {

bool any_simulated(const Config& config) {
  if (config.vehicle.can == "sim:truck") return true;
  if (config.gpio.configured && config.gpio.simulated()) return true;
  if (simulated_mast_sensor(config.mast_sensor.url)) return true;
  return std::any_of(config.lidars.begin(), config.lidars.end(),
                     [](const LidarSection& l) { return l.url.rfind("sim:", 0) == 0; });
}

void open_gpio(const Config& config, Devices& devices) {
  const GpioSection& g = config.gpio;
  if (!g.configured) return;
  if (g.simulated()) {
    hal::GpioLines& chip = devices.sim->gpio();
    devices.estop = {&chip, SimWorld::kEstopLine};
    devices.relay = {&chip, SimWorld::kRelayLine};
    if (!g.beacon.empty()) devices.beacon = {&chip, SimWorld::kBeaconLine};
    if (!g.horn.empty()) devices.horn = {&chip, SimWorld::kHornLine};
    return;
  }
  auto opened = estop::open_safety_gpio({g.estop, g.relay, g.beacon, g.horn});
  if (!opened.ok()) {
    throw std::runtime_error(
        "cannot open the safety GPIO lines: " + std::string(opened.error().what) + " (errno " +
        std::to_string(opened.error().sys_errno) + ")");
  }
  estop::SafetyGpio lines = std::move(opened).value();
  const auto keep = [&devices](std::unique_ptr<hal::GpioLines> l) -> GpioLine {
    if (!l) return {};
    devices.owned_gpio.push_back(std::move(l));
    return {devices.owned_gpio.back().get(), 0};
  };
  devices.estop = keep(std::move(lines.estop));
  devices.relay = keep(std::move(lines.relay));
  devices.beacon = keep(std::move(lines.beacon));
  devices.horn = keep(std::move(lines.horn));
}

void open_mast_sensor(const Config& config, Devices& devices) {
  const std::string& url = config.mast_sensor.url;
  if (url.empty()) return;
  devices.mast_sensor_url = simulated_mast_sensor(url) ? devices.sim->mast_sensor_url() : url;
  auto parsed = hal::parse_modbus_url(devices.mast_sensor_url);
  if (!parsed.ok()) {
    throw std::runtime_error("mast sensor " + devices.mast_sensor_url + ": " + parsed.error().what);
  }
  // Not connected yet: a sensor that is unreachable at start keeps the mast inhibited until it
  // answers, like one that goes away later.
  auto client = hal::LibmodbusClient::create(parsed.value());
  if (!client.ok()) {
    throw std::runtime_error("mast sensor " + devices.mast_sensor_url + ": " + client.error().what);
  }
  devices.mast_sensor = std::move(client).value();
}

}  // namespace

Devices build_devices(const Config& config) {
  Devices devices;
  if (any_simulated(config)) devices.sim = std::make_unique<SimWorld>(config);
  const std::string& url = config.vehicle.can;
  if (url == "sim:truck") {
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
  open_gpio(config, devices);
  open_mast_sensor(config, devices);
  return devices;
}

}  // namespace forklift::app
