#include "vehicle/vehicle_link.hpp"

#include <gtest/gtest.h>

#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"

namespace forklift::vehicle {
namespace {

class VehicleLinkTest : public ::testing::Test {
 protected:
  VehicleLinkTest()
      : bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 2, .seed = 1}),
        daemon_(bus_.connect("forkliftd")),
        truck_(bus_.connect("truck")),
        link_(*daemon_) {}

  void truck_sends(const hal::CanFrame& frame) { ASSERT_TRUE(truck_->send(frame).ok()); }

  std::vector<hal::CanFrame> truck_receives() {
    std::vector<hal::CanFrame> frames;
    for (;;) {
      auto ev = truck_->receive();
      if (!ev.ok() || !ev->has_value()) return frames;
      if ((*ev)->type == hal::CanEvent::Type::kFrame) frames.push_back((*ev)->frame);
    }
  }

  hal::VirtualClock clock_{10.0};
  hal::FakeCanBus bus_;
  std::unique_ptr<hal::CanBus> daemon_;
  std::unique_ptr<hal::CanBus> truck_;
  VehicleLink link_;
};

TEST_F(VehicleLinkTest, AcceptsReportsIntoTheLatestValues) {
  WheelReport wheel;
  wheel.speed_mps = -0.75;
  wheel.encoder_ticks = 123456;
  SystemState state;
  state.mode = Mode::kActive;
  state.reason = Reason::kNone;
  truck_sends(encode(wheel, 0));
  truck_sends(encode(state, 0));
  link_.poll(10.0);
  EXPECT_DOUBLE_EQ(link_.feedback().wheel.speed_mps, -0.75);
  EXPECT_EQ(link_.feedback().wheel.encoder_ticks, 123456U);
  EXPECT_EQ(link_.feedback().system.mode, Mode::kActive);
  EXPECT_DOUBLE_EQ(link_.feedback().wheel_rx_s, 10.0);  // the bus's receive stamp
  EXPECT_EQ(link_.health().accepted, 2U);
  EXPECT_EQ(link_.health().rejected(), 0U);
}

TEST_F(VehicleLinkTest, RejectsAndCountsBadFrames) {
  WheelReport wheel;
  wheel.speed_mps = 1.0;
  truck_sends(encode(wheel, 3));
  truck_sends(encode(wheel, 3));  // repeated counter: stale
  wheel.speed_mps = 9.0;
  hal::CanFrame bad = encode(wheel, 4);
  bad.data[1] ^= 0x40;  // corrupted in transit
  truck_sends(bad);
  hal::CanFrame shortened = encode(wheel, 5);
  shortened.len = 6;
  truck_sends(shortened);
  hal::CanFrame unknown;
  unknown.id = 0x555;
  unknown.len = 8;
  truck_sends(unknown);
  truck_sends(encode(wheel, 8));  // 4..7 never arrived as valid frames
  link_.poll(10.0);
  const LinkHealth& h = link_.health();
  EXPECT_EQ(h.rx_frames, 6U);
  EXPECT_EQ(h.repeated_counter, 1U);
  EXPECT_EQ(h.bad_crc, 1U);
  EXPECT_EQ(h.wrong_length, 1U);
  EXPECT_EQ(h.unknown_id, 1U);
  EXPECT_EQ(h.accepted, 2U);
  EXPECT_EQ(h.lost_frames, 4U);
  EXPECT_EQ(h.rejected(), 4U);
  EXPECT_DOUBLE_EQ(link_.feedback().wheel.speed_mps, 9.0);
}

TEST_F(VehicleLinkTest, SendsFourCommandFramesWithAdvancingCounters) {
  CommandSet commands;
  commands.heartbeat.enable = true;
  commands.drive.enable = true;
  commands.drive.direction = Direction::kForward;
  commands.drive.speed_mps = 0.5;
  commands.steering.angle_rad = 0.1;
  for (int round = 0; round < 17; ++round) ASSERT_TRUE(link_.send(commands).ok());
  const auto frames = truck_receives();
  ASSERT_EQ(frames.size(), 4U * 17U);
  EXPECT_EQ(frames[0].id, ControllerHeartbeat::kId);
  EXPECT_EQ(frames[1].id, DriveCommand::kId);
  EXPECT_EQ(frames[2].id, SteeringCommand::kId);
  EXPECT_EQ(frames[3].id, MastCommand::kId);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    auto decoded = decode(frames[i]);
    ASSERT_TRUE(decoded.ok());
    EXPECT_EQ(message_counter(*decoded), (i / 4) % 16);  // wraps 15 -> 0
  }
  const auto drive = std::get<DriveCommand>(*decode(frames[1]));
  EXPECT_TRUE(drive.enable);
  EXPECT_EQ(drive.direction, Direction::kForward);
  EXPECT_DOUBLE_EQ(drive.speed_mps, 0.5);
}

TEST_F(VehicleLinkTest, CountsRefusedSendsAndBusOff) {
  bus_.set_bus_off(*bus_.index_of("forkliftd"), true);
  EXPECT_FALSE(link_.send(CommandSet{}).ok());
  EXPECT_EQ(link_.health().tx_failed, 4U);  // every frame is still tried
  EXPECT_TRUE(link_.health().bus_off);
}

}  // namespace
}  // namespace forklift::vehicle
