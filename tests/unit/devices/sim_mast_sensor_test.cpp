// The libmodbus client against the simulated sensor, a libmodbus server: over TCP loopback and
// over a pty (RTU), with every injected fault.
#include "sim/sim_mast_sensor.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <memory>
#include <mutex>

#include "hal/linux/modbus_client_libmodbus.hpp"
#include "hal/modbus_errors.hpp"
#include "mast_sensor/register_map.hpp"

namespace forklift::sim {
namespace {

using mast_sensor::MastValues;

// The simulated mast the server reads from its own thread.
class Mast {
 public:
  void set(const MastValues& v) {
    const std::lock_guard<std::mutex> lock(mutex_);
    values_ = v;
  }
  MastValues get() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return values_;
  }

 private:
  std::mutex mutex_;
  MastValues values_{1.5, 0.02, 800.0, mast_sensor::kStatusAllGood};
};

std::unique_ptr<hal::LibmodbusClient> connect(const std::string& url_text) {
  auto url = hal::parse_modbus_url(url_text);
  EXPECT_TRUE(url.ok()) << url_text;
  if (!url) return nullptr;
  auto client = hal::LibmodbusClient::connect(*url);
  EXPECT_TRUE(client.ok()) << url_text << ": " << (client ? "" : client.error().what);
  if (!client) return nullptr;
  return std::move(client).value();
}

void expect_values(hal::ModbusClient& client, bool input, const MastValues& expected) {
  std::array<std::uint16_t, 4> regs{};
  const Result<void> r =
      input ? client.read_input_registers(0, regs) : client.read_holding_registers(0, regs);
  ASSERT_TRUE(r.ok()) << r.error().what;
  std::array<std::uint16_t, 4> want{};
  encode_mast_registers(expected, mast_sensor::RegisterMap{}, mast_sensor::LoadCalibration{}, want);
  EXPECT_EQ(regs, want);
}

void exercise_faults(SimMastSensorServer& server, hal::LibmodbusClient& client, Mast& mast,
                     bool rtu) {
  expect_values(client, true, mast.get());
  mast.set(MastValues{3.25, -0.04, 1200.0, mast_sensor::kStatusAllGood});
  expect_values(client, false, mast.get());

  std::array<std::uint16_t, 4> regs{};
  // Outside the map: the server's own exception, not an injected one.
  auto outside = client.read_input_registers(10, regs);
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(hal::modbus_exception_code(outside.error()), 2);
  EXPECT_STREQ(outside.error().what, "illegal data address");

  ASSERT_TRUE(server.set_fault(MastSensorFault::kException, 6).ok());
  auto busy = client.read_input_registers(0, regs);
  ASSERT_FALSE(busy.ok());
  EXPECT_EQ(hal::classify_modbus_error(busy.error()), hal::ModbusFailure::kException);
  EXPECT_STREQ(busy.error().what, "server device busy");
  EXPECT_EQ(client.counters().last_exception, 6);

  ASSERT_TRUE(server.set_fault(MastSensorFault::kSilent).ok());
  auto silent = client.read_input_registers(0, regs);
  ASSERT_FALSE(silent.ok());
  EXPECT_EQ(silent.error().code, ErrorCode::kTimeout);

  const Result<void> crc = server.set_fault(MastSensorFault::kCorruptCrc);
  if (rtu) {
    ASSERT_TRUE(crc.ok());
    auto corrupt = client.read_input_registers(0, regs);
    ASSERT_FALSE(corrupt.ok());
    EXPECT_EQ(hal::classify_modbus_error(corrupt.error()), hal::ModbusFailure::kCrc);
    EXPECT_EQ(client.counters().crc_errors, 1u);
    EXPECT_EQ(server.stats().corrupted, 1u);
  } else {
    ASSERT_FALSE(crc.ok());
    EXPECT_EQ(crc.error().code, ErrorCode::kNotSupported);
  }

  // Healthy again: the next request gets the current values (no stale reply in the way).
  ASSERT_TRUE(server.set_fault(MastSensorFault::kNone).ok());
  mast.set(MastValues{0.4, 0.0, 0.0, mast_sensor::kStatusReady});
  expect_values(client, true, mast.get());

  EXPECT_EQ(client.counters().exceptions, 2u);
  EXPECT_EQ(client.counters().timeouts, 1u);
  EXPECT_EQ(server.stats().ignored, 1u);
}

TEST(SimMastSensor, ValuesFromTheSimulatedTruck) {
  ForkliftState state;
  state.mast_height_m = 2.2;
  state.tilt_rad = -0.05;
  const MastValues v = mast_values_from(state, 640.0);
  EXPECT_EQ(v.lift_height_m, 2.2);
  EXPECT_EQ(v.tilt_rad, -0.05);
  EXPECT_EQ(v.load_mass_kg, 640.0);
  EXPECT_EQ(v.status_word, mast_sensor::kStatusAllGood);
}

TEST(SimMastSensor, TcpLoopback) {
  Mast mast;
  auto server = SimMastSensorServer::listen_tcp(
      SimMastSensorConfig{}, [&] { return mast.get(); }, "127.0.0.1", 0);
  ASSERT_TRUE(server.ok()) << server.error().what;
  auto client = connect("modbus-tcp://127.0.0.1:" + std::to_string((*server)->port()) +
                        "?unit=1&timeout_ms=150");
  ASSERT_NE(client, nullptr);
  exercise_faults(**server, *client, mast, false);
  EXPECT_EQ((*server)->stats().connections, 1u);
}

TEST(SimMastSensor, RtuOverPty) {
  Mast mast;
  SimMastSensorConfig config;
  config.unit = 3;
  auto server = SimMastSensorServer::open_rtu_pty(config, [&] { return mast.get(); });
  ASSERT_TRUE(server.ok()) << server.error().what;
  auto client =
      connect("modbus-rtu://" + (*server)->pty_path() + "?baud=19200&slave=3&timeout_ms=150");
  ASSERT_NE(client, nullptr);
  exercise_faults(**server, *client, mast, true);
}

TEST(SimMastSensor, RtuIgnoresOtherSlaves) {
  Mast mast;
  SimMastSensorConfig config;
  config.unit = 3;
  auto server = SimMastSensorServer::open_rtu_pty(config, [&] { return mast.get(); });
  ASSERT_TRUE(server.ok());
  auto other = connect("modbus-rtu://" + (*server)->pty_path() + "?slave=4&timeout_ms=100");
  ASSERT_NE(other, nullptr);
  std::array<std::uint16_t, 4> regs{};
  auto r = other->read_input_registers(0, regs);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_EQ((*server)->stats().requests, 0u);
}

TEST(SimMastSensor, TcpClientReconnectsAfterTheServerDroppedIt) {
  Mast mast;
  auto server = SimMastSensorServer::listen_tcp(
      SimMastSensorConfig{}, [&] { return mast.get(); }, "127.0.0.1", 0);
  ASSERT_TRUE(server.ok());
  const std::uint16_t port = (*server)->port();
  auto client = connect("modbus-tcp://127.0.0.1:" + std::to_string(port) + "?timeout_ms=150");
  ASSERT_NE(client, nullptr);
  expect_values(*client, true, mast.get());
  server->reset();  // the module reboots: connection gone
  std::array<std::uint16_t, 4> regs{};
  auto lost = client->read_input_registers(0, regs);
  ASSERT_FALSE(lost.ok());
  auto back = SimMastSensorServer::listen_tcp(
      SimMastSensorConfig{}, [&] { return mast.get(); }, "127.0.0.1", port);
  ASSERT_TRUE(back.ok()) << back.error().what;
  // The client reconnects on its own within a couple of requests.
  bool ok = false;
  for (int i = 0; i < 3 && !ok; ++i) ok = client->read_input_registers(0, regs).ok();
  EXPECT_TRUE(ok);
  EXPECT_GE(client->counters().reconnects, 1u);
}

}  // namespace
}  // namespace forklift::sim
