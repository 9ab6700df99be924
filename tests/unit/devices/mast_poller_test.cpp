#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <thread>

#include "hal/fake/virtual_clock.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"
#include "hal/modbus_errors.hpp"
#include "mast_sensor/poller.hpp"
#include "sim/sim_mast_sensor.hpp"

namespace forklift::mast_sensor {
namespace {

// Answers each read with the next scripted outcome: registers or an error.
class ScriptedClient final : public hal::ModbusClient {
 public:
  struct Step {
    std::array<std::uint16_t, 4> regs{};
    std::optional<Error> error;
  };
  std::deque<Step> script;
  int input_reads = 0;
  int holding_reads = 0;
  std::uint16_t last_address = 0;

  Result<void> read_input_registers(std::uint16_t address, std::span<std::uint16_t> out) override {
    ++input_reads;
    return next(address, out);
  }
  Result<void> read_holding_registers(std::uint16_t address,
                                      std::span<std::uint16_t> out) override {
    ++holding_reads;
    return next(address, out);
  }
  Result<void> write_register(std::uint16_t /*address*/, std::uint16_t /*value*/) override {
    return Error{ErrorCode::kNotSupported, 0, "read only"};
  }

 private:
  Result<void> next(std::uint16_t address, std::span<std::uint16_t> out) {
    last_address = address;
    if (script.empty()) return Error{ErrorCode::kTimeout, 0, "script ran out"};
    const Step step = script.front();
    script.pop_front();
    if (step.error) return *step.error;
    for (std::size_t i = 0; i < out.size() && i < step.regs.size(); ++i) out[i] = step.regs[i];
    return ok();
  }
};

constexpr std::array<std::uint16_t, 4> kGood{1000, 0, 150, kStatusAllGood};
const Error kTimeout{ErrorCode::kTimeout, 110, "Modbus response timeout"};
const Error kCrc{ErrorCode::kMalformed, hal::kModbusErrnoBadCrc, "bad CRC"};
const Error kBusy{ErrorCode::kIo, hal::kModbusErrnoBase + 6, "server device busy"};
const Error kLink{ErrorCode::kDisconnected, 104, "Modbus link lost"};

TEST(MastSensorPoller, RetriesWithinACycleAndCountsEachKindOfError) {
  ScriptedClient client;
  hal::VirtualClock clock(10.0);
  PollerConfig config;
  config.attempts = 3;
  MastSensorPoller poller(client, clock, config);

  bool fresh = true;
  EXPECT_FALSE(poller.latest(&fresh).has_reading);
  EXPECT_FALSE(fresh);
  EXPECT_TRUE(std::isinf(reading_age_s(poller.latest(), clock.now())));

  client.script = {{{}, kTimeout}, {{}, kCrc}, {kGood, {}}};
  EXPECT_TRUE(poller.poll_once());
  const MastSensorSample& s = poller.latest(&fresh);
  EXPECT_TRUE(fresh);
  EXPECT_TRUE(s.has_reading);
  EXPECT_TRUE(s.last_cycle_ok);
  EXPECT_EQ(s.requests, 3u);
  EXPECT_EQ(s.timeouts, 1u);
  EXPECT_EQ(s.crc_errors, 1u);
  EXPECT_DOUBLE_EQ(s.reading.lift_height_m, 1.0);
  EXPECT_DOUBLE_EQ(s.reading.stamp_s, 10.0);
  EXPECT_EQ(client.input_reads, 3);

  clock.advance(0.05);
  client.script = {{{}, kBusy}, {{}, kLink}, {{}, kTimeout}};
  EXPECT_FALSE(poller.poll_once());
  const MastSensorSample& f = poller.latest();
  EXPECT_FALSE(f.last_cycle_ok);
  EXPECT_TRUE(f.has_reading);  // the last good reading stays, and ages
  EXPECT_NEAR(reading_age_s(f, clock.now()), 0.05, 1e-12);
  EXPECT_EQ(f.exceptions, 1u);
  EXPECT_EQ(f.last_exception, 6);
  EXPECT_EQ(f.other_errors, 1u);
  EXPECT_EQ(f.timeouts, 2u);
  EXPECT_EQ(f.last_error, ErrorCode::kTimeout);
  EXPECT_EQ(f.consecutive_failed_cycles, 1u);
  EXPECT_EQ(f.cycles, 2u);

  poller.latest(&fresh);
  EXPECT_FALSE(fresh);  // nothing new since
}

TEST(MastSensorPoller, ConsecutiveFailuresResetOnSuccessAndHoldingRegistersAreUsedWhenMapped) {
  ScriptedClient client;
  hal::VirtualClock clock;
  PollerConfig config;
  config.attempts = 1;
  config.map.kind = RegisterKind::kHolding;
  config.map.first = 40;
  MastSensorPoller poller(client, clock, config);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(poller.poll_once());
  EXPECT_EQ(poller.latest().consecutive_failed_cycles, 3u);
  client.script = {{kGood, {}}};
  EXPECT_TRUE(poller.poll_once());
  EXPECT_EQ(poller.latest().consecutive_failed_cycles, 0u);
  EXPECT_EQ(client.holding_reads, 4);
  EXPECT_EQ(client.input_reads, 0);
  EXPECT_EQ(client.last_address, 40);
}

TEST(MastSensorPoller, ValidateConfig) {
  PollerConfig c;
  EXPECT_TRUE(validate(c).ok());
  c.rate_hz = 0.0;
  EXPECT_STREQ(validate(c).error().what, "mast sensor poll rate must be in (0, 1000] Hz");
  c.rate_hz = 20.0;
  c.attempts = 0;
  EXPECT_STREQ(validate(c).error().what, "mast sensor attempts must be 1..10");
  c.attempts = 2;
  c.map.tilt = 9;
  EXPECT_FALSE(validate(c).ok());
}

// The thread against the simulated sensor over TCP: readings arrive, and when the sensor goes
// silent they stop while the age grows. Bounded waits, no timing asserted.
TEST(MastSensorPoller, ThreadPublishesReadingsFromTheSimulatedSensor) {
  std::atomic<double> height{2.0};
  auto server = sim::SimMastSensorServer::listen_tcp(
      sim::SimMastSensorConfig{},
      [&] {
        return MastValues{height.load(), 0.0, 500.0, kStatusAllGood};
      },
      "127.0.0.1", 0);
  ASSERT_TRUE(server.ok());
  auto url = hal::parse_modbus_url("modbus-tcp://127.0.0.1:" + std::to_string((*server)->port()) +
                                   "?timeout_ms=50");
  ASSERT_TRUE(url.ok());
  auto client = hal::LibmodbusClient::connect(*url);
  ASSERT_TRUE(client.ok());
  hal::MonotonicClock clock;
  PollerConfig config;
  config.rate_hz = 100.0;
  MastSensorPoller poller(**client, clock, config);
  poller.start();

  auto wait_for = [&](auto predicate) {
    for (int i = 0; i < 500; ++i) {
      if (predicate(poller.latest())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  };
  ASSERT_TRUE(wait_for([](const MastSensorSample& s) { return s.has_reading; }));
  EXPECT_NEAR(poller.latest().reading.load_mass_kg, 500.0, 1.5);
  height = 3.5;
  ASSERT_TRUE(wait_for(
      [](const MastSensorSample& s) { return std::abs(s.reading.lift_height_m - 3.5) < 1e-9; }));

  ASSERT_TRUE((*server)->set_fault(sim::MastSensorFault::kSilent).ok());
  ASSERT_TRUE(wait_for([](const MastSensorSample& s) { return s.consecutive_failed_cycles >= 2; }));
  const MastSensorSample stale = poller.latest();
  EXPECT_GT(stale.timeouts, 0u);
  EXPECT_GT(reading_age_s(stale, clock.now()), 0.05);
  poller.stop();
}

}  // namespace
}  // namespace forklift::mast_sensor
