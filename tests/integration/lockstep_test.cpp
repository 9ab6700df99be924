// The daemon's control loop and the simulated truck, in lock-step on a virtual clock over the fake
// CAN bus: the whole command path (bench command -> setpoint -> DBC frames -> gateway -> model ->
// feedback -> odometry) without threads, so time-bounded behaviour is checked exactly and
// deterministically.
#include <gtest/gtest.h>

#include <cmath>

#include "app/control_loop.hpp"
#include "core/alloc_counter.hpp"
#include "core/event_log.hpp"
#include "geometry/pose2.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift {
namespace {

using geometry::kDegToRad;

class LockStep : public ::testing::Test {
 protected:
  LockStep()
      : bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 2, .seed = 7}),
        daemon_ep_(bus_.connect("forkliftd")),
        truck_ep_(bus_.connect("truck")),
        truck_(*truck_ep_, sim::SimTruckConfig{.seed = 3}),
        link_(*daemon_ep_),
        loop_(link_, params(), log_) {}

  static app::ControlLoopParams params() {
    app::ControlLoopParams p;
    p.limits.max_speed_mps = 2.0;
    p.safety_limits.max_speed_mps = {2.0, 0.5, 0.2};
    return p;
  }

  void push(control::OperatorCommand::Kind kind) {
    control::OperatorCommand c;
    c.kind = kind;
    ASSERT_TRUE(loop_.push_command(c));
  }

  // Advances the world by `seconds`: the truck steps every 5 ms (200 Hz), the loop every 10 ms.
  void run(double seconds) {
    const int ticks = static_cast<int>(std::lround(seconds / 0.005));
    for (int i = 0; i < ticks; ++i) {
      ++tick_;
      clock_.set(static_cast<double>(tick_) * 0.005);
      truck_.step(clock_.now());
      if (tick_ % 2 == 0) loop_.step(clock_.now(), static_cast<std::uint64_t>(tick_ / 2));
      core::LogEvent ev;
      while (log_.pop(ev)) {
      }
    }
  }

  void jog(double speed, double steer_deg, double duration) {
    control::OperatorCommand c;
    c.kind = control::OperatorCommand::Kind::kJog;
    c.speed_mps = speed;
    c.steer_rad = steer_deg * kDegToRad;
    c.duration_s = duration;
    ASSERT_TRUE(loop_.push_command(c));
  }

  // The newest time a valid command frame of any stream reached the truck.
  double last_valid_command_s() const {
    double newest = -1.0;
    for (double t : truck_.status().last_valid_s) newest = std::max(newest, t);
    return newest;
  }

  hal::VirtualClock clock_;
  hal::FakeCanBus bus_;
  std::unique_ptr<hal::CanBus> daemon_ep_;
  std::unique_ptr<hal::CanBus> truck_ep_;
  sim::SimTruck truck_;
  core::EventLog log_;
  vehicle::VehicleLink link_;
  app::ControlLoop loop_;
  long tick_ = 0;
};

TEST_F(LockStep, EngagesOnTheEnableEdge) {
  run(0.05);
  EXPECT_EQ(loop_.read_status().feedback.system.mode, vehicle::Mode::kReady);
  run(1.0);
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kActive);
  EXPECT_EQ(loop_.read_status().feedback.system.mode, vehicle::Mode::kActive);
  EXPECT_EQ(loop_.read_status().safety_state, safety::State::kNormal);
  EXPECT_TRUE(loop_.read_status().relay_enable);
  EXPECT_EQ(truck_.status().activations, 1U);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);  // engaged, braked, not moving
}

TEST_F(LockStep, JogMovesTheTruckAndOdometryFollows) {
  run(1.0);
  jog(0.5, 10.0, 2.5);
  run(2.0);
  EXPECT_NEAR(truck_.state().speed_mps, 0.5, 0.02);
  EXPECT_NEAR(truck_.state().steering_angle_rad, 10.0 * kDegToRad, 0.2 * kDegToRad);
  const app::LoopStatus& moving = loop_.read_status();
  EXPECT_NEAR(moving.feedback.wheel.speed_mps, 0.5, 0.02);
  EXPECT_GT(moving.jog_remaining_s, 0.0);
  run(3.0);  // the jog expires at 2.5 s; the truck brakes to a stop
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);
  const app::LoopStatus& s = loop_.read_status();
  // Dead reckoning from wheel speed and steering agrees with the model's ground truth.
  EXPECT_GT(truck_.state().odometer_m, 0.8);
  EXPECT_NEAR(s.odometry_distance_m, truck_.state().odometer_m, 0.02);
  EXPECT_NEAR(s.odometry.x_m, truck_.state().x_m, 0.03);
  EXPECT_NEAR(s.odometry.y_m, truck_.state().y_m, 0.03);
  EXPECT_NEAR(s.odometry.yaw_rad, truck_.state().yaw_rad, 0.01);
  EXPECT_GT(s.odometry.yaw_rad, 0.0);  // positive steer turned left
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kActive);
  EXPECT_EQ(truck_.status().rejected_bad_crc + truck_.status().rejected_repeated_counter, 0U);
}

// Cutting the command stream on the bus: the truck must report the timeout and brake within
// 100 ms plus one period, and stand still within the stopping distance of docs/sim-truck.md.
TEST_F(LockStep, CutCommandStreamBrakesWithinTimeoutAndStoppingDistance) {
  run(1.0);
  jog(0.5, 0.0, 10.0);
  run(2.0);
  ASSERT_NEAR(truck_.state().speed_mps, 0.5, 0.01);
  bus_.set_drop_probability(*bus_.index_of("forkliftd"), 1.0);
  const double cut_s = clock_.now();
  run(1.5);
  const sim::DbwGatewayStatus& g = truck_.status();
  EXPECT_EQ(g.timeouts, 1U);
  EXPECT_EQ(g.mode, vehicle::Mode::kReady);
  EXPECT_EQ(g.reason, vehicle::Reason::kCommandTimeout);
  const double last_command = last_valid_command_s();
  EXPECT_LE(last_command, cut_s + 0.005);  // the last frame sent before the cut lands next step
  EXPECT_GE(g.stop_started_s - last_command, 0.100);
  EXPECT_LE(g.stop_started_s - last_command, 0.100 + 0.010);
  const double d_stop = 0.5 * 0.110 + 0.5 * 0.5 / (2.0 * 1.5);  // docs/sim-truck.md: 0.138 m
  EXPECT_NEAR(g.stop_start_speed_mps, 0.5, 0.01);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);
  const double stopped_in = truck_.state().odometer_m -
                            (g.stop_start_odometer_m - 0.5 * (g.stop_started_s - last_command));
  EXPECT_LE(stopped_in, d_stop);
  // The daemon sees the truck report the timeout on its (still working) feedback stream.
  const app::LoopStatus& s = loop_.read_status();
  EXPECT_EQ(s.feedback.system.reason, vehicle::Reason::kCommandTimeout);
  EXPECT_EQ(s.safety_state, safety::State::kLatched);
  EXPECT_EQ(s.safety_reason, safety::Reason::kTruckFault);
  EXPECT_FALSE(s.enable_sent);

  // Restoring the bus does not restart the truck by itself, nor does a motion command; a reset
  // does, with a fresh enable edge.
  bus_.clear_faults();
  run(1.0);
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kReady);
  jog(0.3, 0.0, 1.0);
  run(0.8);
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kReady);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);
  push(control::OperatorCommand::Kind::kReset);
  run(0.5);
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kActive);
  EXPECT_EQ(loop_.read_status().safety_state, safety::State::kNormal);
  jog(0.3, 0.0, 1.0);
  run(0.8);
  EXPECT_GT(truck_.state().speed_mps, 0.1);
}

TEST_F(LockStep, LostFeedbackMakesTheDaemonStopTheTruck) {
  run(1.0);
  jog(0.5, 0.0, 10.0);
  run(2.0);
  bus_.set_drop_probability(*bus_.index_of("truck"), 1.0);  // reports stop arriving
  const double cut_s = clock_.now();
  double held_at = -1.0;
  for (int i = 0; i < 100 && held_at < 0.0; ++i) {
    run(0.01);
    if (loop_.read_status().safety_state == safety::State::kStopping) held_at = clock_.now();
  }
  ASSERT_GT(held_at, 0.0);
  EXPECT_EQ(loop_.read_status().safety_reason, safety::Reason::kFeedbackLost);
  // Two wheel-report periods (the supervisor's timeout) plus the cycle that notices.
  EXPECT_LE(held_at - cut_s, 0.02 + 0.01 + 1e-9);
  run(1.0);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);  // the daemon's brake command stopped it
  EXPECT_EQ(truck_.status().applied.brake > 0.0 || !truck_.status().applied.enabled, true);
}

TEST_F(LockStep, ShutdownStopsThenDisables) {
  run(1.0);
  jog(1.0, 0.0, 10.0);
  run(2.0);
  ASSERT_GT(truck_.state().speed_mps, 0.9);
  loop_.request_shutdown();
  double stopped_at = -1.0;
  for (int i = 0; i < 500 && stopped_at < 0.0; ++i) {
    run(0.01);
    if (loop_.stopped()) stopped_at = clock_.now();
  }
  ASSERT_GT(stopped_at, 0.0);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);
  EXPECT_EQ(loop_.read_status().phase, app::LoopPhase::kStopped);
  EXPECT_FALSE(loop_.read_status().enable_sent);
  run(0.2);
  EXPECT_NE(truck_.status().mode, vehicle::Mode::kActive);
}

TEST_F(LockStep, OperatorStopHoldsUntilTheNextCommand) {
  run(1.0);
  jog(0.5, 0.0, 10.0);
  run(1.0);
  control::OperatorCommand stop;
  stop.kind = control::OperatorCommand::Kind::kStop;
  ASSERT_TRUE(loop_.push_command(stop));
  run(1.0);
  EXPECT_DOUBLE_EQ(truck_.state().speed_mps, 0.0);
  EXPECT_EQ(loop_.read_status().safety_state, safety::State::kNormal);  // not a fault
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kActive);              // stopped, still engaged
}

TEST_F(LockStep, CorruptedFramesAreCountedNotActedOn) {
  run(1.0);
  // Sporadic corruption: single reports lost now and then, never two in a row here.
  bus_.set_corrupt_probability(*bus_.index_of("truck"), 0.02);
  run(2.0);
  const app::LoopStatus& s = loop_.read_status();
  EXPECT_GT(s.health.bad_crc, 5U);
  EXPECT_GT(s.health.accepted, 100U);
  EXPECT_EQ(s.safety_state, safety::State::kNormal);  // enough good feedback still arrives
  // Heavy corruption loses consecutive reports: that is lost feedback, and the truck stops.
  bus_.set_corrupt_probability(*bus_.index_of("truck"), 0.5);
  run(1.0);
  EXPECT_NE(loop_.read_status().safety_state, safety::State::kNormal);
  EXPECT_EQ(loop_.read_status().safety_reason, safety::Reason::kFeedbackLost);
}

TEST_F(LockStep, LoopStepDoesNotAllocate) {
  run(1.0);
  jog(0.5, 5.0, 1.0);
  const std::uint64_t before = core::alloc_counter::thread_count();
  {
    core::alloc_counter::ScopedCounting counting;
    for (int i = 0; i < 300; ++i) {
      ++tick_;
      clock_.set(static_cast<double>(tick_) * 0.005);
      if (tick_ % 2 == 0) loop_.step(clock_.now(), static_cast<std::uint64_t>(tick_));
      truck_.step(clock_.now());
    }
  }
  EXPECT_EQ(core::alloc_counter::thread_count() - before, 0U);
  EXPECT_GT(truck_.state().odometer_m, 0.1);
}

}  // namespace
}  // namespace forklift
