#include "control/bench_commander.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace forklift::control {
namespace {

OperatorCommand jog(double speed, double steer, double duration) {
  OperatorCommand c;
  c.kind = OperatorCommand::Kind::kJog;
  c.speed_mps = speed;
  c.steer_rad = steer;
  c.duration_s = duration;
  return c;
}

TEST(BenchCommander, JogHoldsForItsDurationThenStops) {
  BenchCommander b(BenchLimits{});
  EXPECT_FALSE(b.setpoint(0.0).motion);
  b.apply(jog(0.5, 0.1, 2.0), 10.0);
  EXPECT_TRUE(b.setpoint(10.0).motion);
  EXPECT_DOUBLE_EQ(b.setpoint(11.9).speed_mps, 0.5);
  EXPECT_DOUBLE_EQ(b.jog_remaining_s(11.0), 1.0);
  const Setpoint after = b.setpoint(12.0);
  EXPECT_FALSE(after.motion);
  EXPECT_DOUBLE_EQ(after.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(after.steer_rad, 0.1);  // steering held while braking
  EXPECT_DOUBLE_EQ(b.jog_remaining_s(12.5), 0.0);
}

TEST(BenchCommander, ClampsToLimits) {
  BenchLimits limits;
  limits.max_speed_mps = 1.0;
  limits.max_steer_rad = 0.5;
  limits.max_duration_s = 3.0;
  BenchCommander b(limits);
  b.apply(jog(-7.0, 2.0, 100.0), 0.0);
  EXPECT_DOUBLE_EQ(b.setpoint(0.0).speed_mps, -1.0);
  EXPECT_DOUBLE_EQ(b.setpoint(0.0).steer_rad, 0.5);
  EXPECT_TRUE(b.setpoint(2.99).motion);
  EXPECT_FALSE(b.setpoint(3.0).motion);
  b.apply(jog(std::nan(""), 0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(b.setpoint(0.5).speed_mps, 0.0);
}

TEST(BenchCommander, StopAndCancelEndMotion) {
  BenchCommander b(BenchLimits{});
  b.apply(jog(0.5, 0.0, 5.0), 0.0);
  OperatorCommand stop;
  stop.kind = OperatorCommand::Kind::kStop;
  b.apply(stop, 1.0);
  EXPECT_FALSE(b.setpoint(1.0).motion);
  b.apply(jog(0.5, 0.0, 5.0), 2.0);
  b.cancel();
  EXPECT_FALSE(b.setpoint(2.1).motion);
}

TEST(BenchCommander, MastLiftExpiresTiltHolds) {
  BenchCommander b(BenchLimits{});
  OperatorCommand m;
  m.kind = OperatorCommand::Kind::kMast;
  m.has_lift = true;
  m.lift_mps = 0.2;
  m.has_tilt = true;
  m.tilt_rad = 0.05;
  m.duration_s = 1.0;
  b.apply(m, 0.0);
  EXPECT_DOUBLE_EQ(b.setpoint(0.5).lift_mps, 0.2);
  EXPECT_DOUBLE_EQ(b.setpoint(1.5).lift_mps, 0.0);
  EXPECT_DOUBLE_EQ(b.setpoint(1.5).tilt_rad, 0.05);
  EXPECT_FALSE(b.setpoint(0.5).motion);  // the mast alone does not release the drive brake
}

}  // namespace
}  // namespace forklift::control
