// What the loop thread calls every tick must not allocate: the e-stop input, the relay and light
// outputs, and reading the mast sensor's latest sample while its poll thread publishes.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "core/alloc_counter.hpp"
#include "estop/estop_input.hpp"
#include "estop/safety_outputs.hpp"
#include "hal/fake/fake_gpio_chip.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"
#include "mast_sensor/poller.hpp"
#include "sim/sim_mast_sensor.hpp"

namespace forklift {
namespace {

TEST(LoopSide, TickCallsDoNotAllocate) {
  auto server = sim::SimMastSensorServer::listen_tcp(
      sim::SimMastSensorConfig{}, [] { return mast_sensor::MastValues{}; }, "127.0.0.1", 0);
  ASSERT_TRUE(server.ok());
  auto url = hal::parse_modbus_url("modbus-tcp://127.0.0.1:" + std::to_string((*server)->port()) +
                                   "?timeout_ms=100");
  ASSERT_TRUE(url.ok());
  auto client = hal::LibmodbusClient::connect(*url);
  ASSERT_TRUE(client.ok());
  hal::MonotonicClock monotonic;
  mast_sensor::PollerConfig config;
  config.rate_hz = 200.0;
  mast_sensor::MastSensorPoller poller(**client, monotonic, config);
  poller.start();

  hal::FakeGpioChip chip(4);
  hal::VirtualClock clock;
  estop::EstopInput estop(chip, estop::EstopConfig{});
  estop::EnableRelay relay(chip, 1, estop::RelayMode::kPulsed);
  estop::OutputLine beacon(chip, 2);
  chip.set_input(0, true);

  std::uint64_t fresh_samples = 0;
  std::uint64_t allocations = 0;
  {
    core::alloc_counter::ScopedCounting counting;
    const std::uint64_t before = core::alloc_counter::thread_count();
    for (int tick = 0; tick < 300; ++tick) {
      const double now = clock.advance(0.01);
      const bool released = !estop.update(now).pressed;
      (void)relay.update(released);
      (void)beacon.set(released);
      bool fresh = false;
      const mast_sensor::MastSensorSample& s = poller.latest(&fresh);
      if (fresh) ++fresh_samples;
      (void)mast_sensor::reading_age_s(s, monotonic.now());
      if (tick % 10 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    allocations = core::alloc_counter::thread_count() - before;
  }
  poller.stop();
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(fresh_samples, 0u);  // the poll thread really was publishing meanwhile
  EXPECT_TRUE(chip.output(2));   // released after the debounce: beacon on
}

}  // namespace
}  // namespace forklift
