// The supervisor on virtual time: every input, limit and reaction of docs/safety.md.
#include "safety/supervisor.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace forklift::safety {
namespace {

using vehicle::Mode;

constexpr double kDt = 0.01;

class SupervisorTest : public ::testing::Test {
 protected:
  SupervisorTest() : sup_(limits_, timeouts_) {
    request_.engage = true;
    feedback_.system.mode = Mode::kReady;
    feedback_.system.reason = vehicle::Reason::kWaitEnableEdge;
    feedback_.mast.height_m = 0.1;
  }

  // One tick at now_: fresh feedback unless `fresh` is false, truck mode following the enable
  // (READY -> ACTIVE on enable, like the real truck, one tick later).
  Output tick(bool fresh = true) {
    now_ += kDt;
    if (fresh) {
      feedback_.wheel_rx_s = now_;
      feedback_.system_rx_s = now_;
    }
    in_.now_s = now_;
    in_.feedback = &feedback_;
    Output out = sup_.step(in_, request_);
    in_.reset_requested = false;
    if (follow_truck_) {
      if (out.commands.heartbeat.enable && feedback_.system.mode == Mode::kReady) {
        feedback_.system.mode = Mode::kActive;
      } else if (!out.commands.heartbeat.enable && feedback_.system.mode == Mode::kActive) {
        feedback_.system.mode = Mode::kReady;
      }
      // The truck's speed follows the command exactly (brake: stops at once).
      feedback_.wheel.speed_mps = out.commands.drive.brake_ratio > 0.0 ? 0.0
                                  : out.commands.drive.direction == vehicle::Direction::kReverse
                                      ? -out.commands.drive.speed_mps
                                      : out.commands.drive.speed_mps;
    }
    return out;
  }

  Output run(double seconds, bool fresh = true) {
    Output out;
    for (int i = 0; i < static_cast<int>(std::lround(seconds / kDt)); ++i) out = tick(fresh);
    return out;
  }

  // Healthy and engaged, driving at `speed`.
  Output drive(double speed) {
    request_.motion = true;
    request_.speed_mps = speed;
    return run(3.0);
  }

  // A fresh supervisor with the limits as the test changed them.
  void rebuild() { sup_ = Supervisor(limits_, timeouts_); }

  static double signed_speed(const Output& out) {
    return out.commands.drive.direction == vehicle::Direction::kReverse
               ? -out.commands.drive.speed_mps
               : out.commands.drive.speed_mps;
  }

  Limits limits_{};
  Timeouts timeouts_{};
  Supervisor sup_;
  vehicle::VehicleFeedback feedback_{};
  Inputs in_{};
  Request request_{};
  double now_ = 100.0;
  bool follow_truck_ = true;
};

TEST_F(SupervisorTest, StartsLatchedUntilFeedbackThenEngagesWithAnEdge) {
  Output out = tick(false);
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_EQ(out.reason, Reason::kStartup);
  EXPECT_FALSE(out.commands.heartbeat.enable);
  EXPECT_FALSE(out.commands.steering.enable);
  EXPECT_FALSE(out.commands.drive.enable);
  EXPECT_FALSE(out.commands.mast.enable);
  EXPECT_EQ(out.commands.heartbeat.state, vehicle::ControllerState::kFault);
  EXPECT_EQ(out.commands.drive.brake_ratio, 1.0);
  out = tick();
  EXPECT_EQ(out.state, State::kNormal);
  EXPECT_EQ(out.reason, Reason::kNone);
  EXPECT_EQ(out.commands.heartbeat.state, vehicle::ControllerState::kRunning);
  EXPECT_TRUE(out.commands.heartbeat.enable);  // first 1 after 0s: the edge
  EXPECT_TRUE(out.commands.steering.enable);
  EXPECT_TRUE(out.commands.drive.enable);
  EXPECT_TRUE(out.commands.mast.enable);
  EXPECT_TRUE(out.relay_enable);
  EXPECT_TRUE(out.beacon);
}

TEST_F(SupervisorTest, LateFirstFeedbackDoesNotLatch) {
  run(2.0, false);  // longer than the start-up grace
  EXPECT_EQ(sup_.state(), State::kLatched);
  EXPECT_EQ(sup_.reason(), Reason::kStartup);
  EXPECT_EQ(tick().state, State::kNormal);
}

TEST_F(SupervisorTest, NotEngagedWithoutRequestOrReadyTruck) {
  request_.engage = false;
  EXPECT_FALSE(tick().commands.heartbeat.enable);
  request_.engage = true;
  feedback_.system.mode = Mode::kReady;
  follow_truck_ = false;
  feedback_.system.mode = Mode::kFault;
  const Output out = tick();
  EXPECT_FALSE(out.commands.heartbeat.enable);
  EXPECT_EQ(out.reason, Reason::kTruckFault);
}

TEST_F(SupervisorTest, RetriesTheEdgeWhenTheTruckStaysReady) {
  follow_truck_ = false;
  EXPECT_TRUE(tick().commands.heartbeat.enable);
  EXPECT_TRUE(run(0.28).commands.heartbeat.enable);  // held while the truck may still report
  int ticks = 0;
  while (tick().commands.heartbeat.enable && ticks < 10) ++ticks;  // a 0 once 0.3 s passed ...
  EXPECT_LE(ticks, 3);
  EXPECT_TRUE(tick().commands.heartbeat.enable);  // ... and a new edge
}

TEST_F(SupervisorTest, SpeedRampsAtTheAccelerationLimitAndClampsToTheModeLimit) {
  tick();
  request_.motion = true;
  request_.speed_mps = 5.0;
  Output out = tick();
  EXPECT_NEAR(out.commands.drive.speed_mps, limits_.max_accel_mps2 * kDt, 1e-12);
  EXPECT_TRUE(out.speed_limited);
  out = run(5.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 1.5, 1e-9);  // travel limit
  request_.mode = SpeedMode::kApproach;
  out = tick();
  EXPECT_NEAR(out.commands.drive.speed_mps, 1.5 - limits_.max_decel_mps2 * kDt, 1e-9);
  out = run(2.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.5, 1e-9);
  request_.mode = SpeedMode::kInsertion;
  out = run(2.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.2, 1e-9);
  EXPECT_GT(sup_.clamped(), 0U);
}

TEST_F(SupervisorTest, ReverseAndStandstillBrake) {
  Output out = drive(0.4);
  EXPECT_EQ(out.commands.drive.direction, vehicle::Direction::kForward);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.4, 1e-9);
  EXPECT_EQ(out.commands.drive.brake_ratio, 0.0);
  out = drive(-0.4);
  EXPECT_EQ(out.commands.drive.direction, vehicle::Direction::kReverse);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.4, 1e-9);
  EXPECT_EQ(out.commands.drive.brake_ratio, 0.0);
  request_.motion = false;
  out = run(1.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_EQ(out.commands.drive.brake_ratio, 1.0);
  EXPECT_EQ(out.commands.drive.direction, vehicle::Direction::kNeutral);
  EXPECT_EQ(out.state, State::kNormal);  // a requested stop is not a fault
}

TEST_F(SupervisorTest, NonFiniteRequestsAreZero) {
  tick();
  request_.motion = true;
  request_.speed_mps = std::nan("");
  request_.steer_rad = INFINITY;
  request_.lift_mps = std::nan("");
  request_.tilt_rad = std::nan("");
  const Output out = run(1.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_EQ(out.commands.steering.angle_rad, 0.0);
  EXPECT_EQ(out.commands.mast.lift_velocity_mps, 0.0);
  EXPECT_EQ(out.commands.mast.tilt_angle_rad, 0.0);
}

TEST_F(SupervisorTest, SteeringAngleAndRateLimits) {
  tick();
  request_.steer_rad = 3.0;
  Output out = tick();
  EXPECT_NEAR(out.commands.steering.angle_rad, limits_.max_steer_rate_radps * kDt, 1e-12);
  out = run(3.0);
  EXPECT_NEAR(out.commands.steering.angle_rad, limits_.max_steer_rad, 1e-12);
  request_.steer_rad = -3.0;
  out = run(0.5);
  EXPECT_NEAR(out.commands.steering.angle_rad,
              limits_.max_steer_rad - 0.5 * limits_.max_steer_rate_radps, 1e-9);
}

TEST_F(SupervisorTest, MastRangeRatesAndNoMotionAboveSpeed) {
  tick();
  request_.lift_mps = 1.0;
  Output out = tick();
  EXPECT_DOUBLE_EQ(out.commands.mast.lift_velocity_mps, limits_.max_lift_mps);
  feedback_.mast.height_m = limits_.max_height_m;
  EXPECT_EQ(tick().commands.mast.lift_velocity_mps, 0.0);  // at the top: no more lift
  request_.lift_mps = -0.2;
  EXPECT_DOUBLE_EQ(tick().commands.mast.lift_velocity_mps, -0.2);
  feedback_.mast.height_m = limits_.min_height_m;
  EXPECT_EQ(tick().commands.mast.lift_velocity_mps, 0.0);  // at the bottom: no more lowering
  request_.lift_mps = 0.2;
  EXPECT_DOUBLE_EQ(tick().commands.mast.lift_velocity_mps, 0.2);  // but lifting from it
  request_.lift_mps = -0.2;
  feedback_.mast.height_m = 0.3;
  request_.tilt_rad = 1.0;
  out = tick();
  EXPECT_NEAR(out.commands.mast.tilt_angle_rad, limits_.max_tilt_rate_radps * kDt, 1e-12);
  out = run(3.0);
  EXPECT_EQ(out.state, State::kNormal) << to_string(out.reason);
  EXPECT_NEAR(out.commands.mast.tilt_angle_rad, limits_.max_tilt_rad, 1e-12);
  // Driving faster than the mast-motion limit: no lift, tilt held.
  request_.lift_mps = 0.0;
  drive(0.5);
  request_.lift_mps = 0.2;
  request_.tilt_rad = 0.0;
  out = run(0.5);
  EXPECT_TRUE(out.mast_inhibited);
  EXPECT_EQ(out.commands.mast.lift_velocity_mps, 0.0);
  EXPECT_NEAR(out.commands.mast.tilt_angle_rad, limits_.max_tilt_rad, 1e-9);
}

TEST_F(SupervisorTest, NoDrivingWithARaisedLoad) {
  tick();
  feedback_.mast.height_m = limits_.travel_height_m + 0.1;
  in_.load_mass_kg = 800.0;
  Output out = drive(1.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_TRUE(out.speed_limited);
  in_.load_mass_kg = 0.0;  // empty tines may travel raised
  out = run(3.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 1.0, 1e-9);
}

TEST_F(SupervisorTest, ARaisedLoadOnlyCreepsInInsertionMode) {
  tick();
  feedback_.mast.height_m = limits_.travel_height_m + 0.8;  // at a truck bed
  in_.load_mass_kg = 800.0;
  limits_.max_speed_mps[static_cast<std::size_t>(SpeedMode::kInsertion)] = 0.3;
  limits_.raised_load_speed_mps = 0.15;
  rebuild();
  tick();
  request_.mode = SpeedMode::kInsertion;
  Output out = drive(-1.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.15, 1e-9);  // the creep, below the mode's limit
  EXPECT_EQ(out.commands.drive.direction, vehicle::Direction::kReverse);
  EXPECT_TRUE(out.speed_limited);
  request_.mode = SpeedMode::kApproach;  // any other mode: no driving
  out = run(2.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  request_.mode = SpeedMode::kInsertion;
  limits_.raised_load_speed_mps = 0.5;  // a creep above the mode's limit: the mode's
  rebuild();
  tick();
  out = drive(1.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.3, 1e-9);
  in_.mast_sensor.required = true;  // the load unknown (sensor silent): nothing moves raised
  in_.mast_sensor.last_s = -1.0;
  out = run(1.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
}

TEST_F(SupervisorTest, MastSensorLostInhibitsTheMastAndLimitsToCrawl) {
  in_.mast_sensor.required = true;
  request_.motion = true;
  request_.speed_mps = 1.0;
  Output out;
  for (int i = 0; i < 300; ++i) {  // readings every 100 ms
    if (i % 10 == 0) in_.mast_sensor.last_s = now_;
    out = tick();
  }
  EXPECT_NEAR(out.commands.drive.speed_mps, 1.0, 1e-9);
  request_.motion = false;
  request_.lift_mps = 0.2;
  for (int i = 0; i < 200; ++i) {
    if (i % 10 == 0) in_.mast_sensor.last_s = now_;
    out = tick();
  }
  EXPECT_FALSE(out.mast_inhibited);
  EXPECT_DOUBLE_EQ(out.commands.mast.lift_velocity_mps, 0.2);
  request_.motion = true;
  out = run(timeouts_.mast_sensor_s + 0.02);  // no new sensor reading
  EXPECT_TRUE(out.mast_inhibited);
  EXPECT_EQ(out.commands.mast.lift_velocity_mps, 0.0);
  out = run(2.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, limits_.crawl_speed_mps, 1e-9);
  EXPECT_EQ(out.state, State::kNormal);                     // not a stop
  feedback_.mast.height_m = limits_.travel_height_m + 0.2;  // load not low: no driving at all
  out = run(1.0);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
}

// Controlled stop: ramps at stop_decel, holds the brake, keeps the mast still, latches.
TEST_F(SupervisorTest, FeedbackLostStopsWithinTwoPeriodsAndRamps) {
  follow_truck_ = true;
  drive(1.0);
  feedback_.mast.tilt_angle_rad = 0.03;
  request_.lift_mps = 0.2;
  // Reports stop: the stop must be commanded within 2 feedback periods (20 ms) of the last one.
  const double last = now_;
  Output out;
  double stop_at = -1.0;
  for (int i = 0; i < 10 && stop_at < 0.0; ++i) {
    out = tick(false);
    if (out.state == State::kStopping) stop_at = now_;
  }
  ASSERT_GT(stop_at, 0.0);
  EXPECT_LE(stop_at - last, 2 * 0.01 + 1e-9);
  EXPECT_EQ(out.reason, Reason::kFeedbackLost);
  EXPECT_LT(out.commands.drive.speed_mps, 1.0);
  EXPECT_NEAR(out.commands.drive.speed_mps, 1.0 - limits_.stop_decel_mps2 * kDt, 1e-9);
  EXPECT_EQ(out.commands.mast.lift_velocity_mps, 0.0);
  EXPECT_DOUBLE_EQ(out.commands.mast.tilt_angle_rad, 0.03);
  EXPECT_FALSE(out.relay_enable);
  EXPECT_TRUE(out.commands.heartbeat.enable);  // still engaged so the truck follows the ramp
  out = run(1.2, true);                        // feedback back, but the stop goes on and latches
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_EQ(out.commands.drive.brake_ratio, 1.0);
  EXPECT_FALSE(out.commands.heartbeat.enable);
  EXPECT_EQ(out.reason, Reason::kFeedbackLost);
  request_.motion = true;
  EXPECT_EQ(run(1.0).commands.drive.speed_mps, 0.0);  // motion refused until reset
}

TEST_F(SupervisorTest, StaleSystemStateAloneIsFeedbackLost) {
  drive(0.5);
  for (int i = 0; i < 9; ++i) {  // 90 ms without a system state: within its two 50 ms periods
    now_ += kDt;
    feedback_.wheel_rx_s = now_;
    in_.now_s = now_;
    sup_.step(in_, request_);
  }
  EXPECT_EQ(sup_.state(), State::kNormal);
  for (int i = 0; i < 3; ++i) {
    now_ += kDt;
    feedback_.wheel_rx_s = now_;
    in_.now_s = now_;
    sup_.step(in_, request_);
  }
  EXPECT_EQ(sup_.state(), State::kStopping);
  EXPECT_EQ(sup_.reason(), Reason::kFeedbackLost);
}

TEST_F(SupervisorTest, ResetNeedsCausesGoneAndMakesAFreshEdge) {
  drive(0.5);
  in_.estop_pressed = true;
  Output out = tick();
  EXPECT_EQ(out.reason, Reason::kEstop);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);  // zero on the next tick, not a ramp
  EXPECT_EQ(out.commands.drive.brake_ratio, 1.0);
  EXPECT_FALSE(out.relay_enable);  // relay dropped at once
  out = run(0.5);
  EXPECT_EQ(out.state, State::kLatched);
  in_.reset_requested = true;  // refused while the e-stop is still pressed
  EXPECT_EQ(tick().state, State::kLatched);
  in_.estop_pressed = false;  // release alone does not restart
  out = run(0.5);
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_FALSE(out.commands.heartbeat.enable);
  in_.reset_requested = true;
  out = tick();
  EXPECT_EQ(out.state, State::kNormal);
  EXPECT_EQ(out.reason, Reason::kNone);
  EXPECT_EQ(sup_.reason(), Reason::kNone);
  EXPECT_FALSE(out.commands.heartbeat.enable);  // the 0 of the fresh edge
  EXPECT_TRUE(tick().commands.heartbeat.enable);
  out = drive(0.5);
  EXPECT_NEAR(out.commands.drive.speed_mps, 0.5, 1e-9);
}

TEST_F(SupervisorTest, EstopAtStartLatches) {
  in_.estop_pressed = true;
  Output out = tick();
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_EQ(out.reason, Reason::kEstop);
  in_.estop_pressed = false;
  EXPECT_EQ(run(0.5).state, State::kLatched);
  in_.reset_requested = true;
  EXPECT_EQ(tick().state, State::kNormal);
}

TEST_F(SupervisorTest, TruckReportsAreFaults) {
  struct Case {
    const char* name;
    void (*apply)(vehicle::VehicleFeedback&);
    Reason expected;
  };
  const Case cases[] = {
      {"truck e-stop", [](vehicle::VehicleFeedback& f) { f.system.estop = true; },
       Reason::kTruckEstop},
      {"override", [](vehicle::VehicleFeedback& f) { f.system.override_active = true; },
       Reason::kOverride},
      {"override latched", [](vehicle::VehicleFeedback& f) { f.system.override_latched = true; },
       Reason::kOverride},
      {"fault mode", [](vehicle::VehicleFeedback& f) { f.system.mode = Mode::kFault; },
       Reason::kTruckFault},
      {"manual mode", [](vehicle::VehicleFeedback& f) { f.system.mode = Mode::kManual; },
       Reason::kTruckFault},
      {"left active", [](vehicle::VehicleFeedback& f) { f.system.mode = Mode::kReady; },
       Reason::kTruckFault},
  };
  for (const Case& c : cases) {
    Supervisor sup(limits_, timeouts_);
    vehicle::VehicleFeedback fb{};
    fb.system.mode = Mode::kReady;
    Inputs in{};
    in.feedback = &fb;
    Request req{};
    req.engage = true;
    double now = 0.0;
    for (int i = 0; i < 50; ++i) {  // engage and settle
      now += kDt;
      fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
      if (sup.step(in, req).commands.heartbeat.enable) fb.system.mode = Mode::kActive;
    }
    ASSERT_EQ(sup.state(), State::kNormal) << c.name;
    c.apply(fb);
    now += kDt;
    fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
    const Output out = sup.step(in, req);
    EXPECT_NE(out.state, State::kNormal) << c.name;
    EXPECT_EQ(out.reason, c.expected) << c.name;
    EXPECT_EQ(out.commands.drive.brake_ratio, 1.0) << c.name;
  }
}

TEST_F(SupervisorTest, BusOffStopsAndNeedsReset) {
  drive(0.5);
  in_.bus_off = true;
  Output out = tick();
  EXPECT_EQ(out.reason, Reason::kBusOff);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  in_.bus_off = false;  // the controller recovered
  out = run(1.0);
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  in_.reset_requested = true;
  EXPECT_EQ(tick().state, State::kNormal);
}

TEST_F(SupervisorTest, LidarLostWhileMovingStopsWithinThreeScanPeriods) {
  in_.lidars[0].required = true;
  in_.lidars[0].last_s = now_;
  request_.mode = SpeedMode::kApproach;
  request_.motion = true;
  request_.speed_mps = 0.5;
  for (int i = 0; i < 300; ++i) {  // scans every 25 ms
    if (i % 3 == 0) in_.lidars[0].last_s = now_;
    tick();
  }
  ASSERT_EQ(sup_.state(), State::kNormal);
  const double last_scan = in_.lidars[0].last_s;
  double stop_at = -1.0;
  for (int i = 0; i < 20 && stop_at < 0.0; ++i) {
    if (tick().state == State::kStopping) stop_at = now_;
  }
  ASSERT_GT(stop_at, 0.0);
  EXPECT_LE(stop_at - last_scan, 3 * 0.025 + kDt + 1e-9);
  EXPECT_EQ(sup_.reason(), Reason::kLidarLost);
  in_.lidars[1].required = false;  // a LIDAR the mode does not need is never a fault
}

TEST_F(SupervisorTest, CommandSourceHeartbeat) {
  in_.command_source.required = true;
  in_.command_source.last_s = now_;
  drive(0.0);  // 3 s without a heartbeat: stopped
  EXPECT_EQ(sup_.reason(), Reason::kCommandSourceLost);
}

TEST_F(SupervisorTest, BurstOfLateCyclesStops) {
  drive(0.5);
  for (std::uint32_t i = 0; i + 1 < timeouts_.late_cycles_limit; ++i) {
    in_.cycle_late = true;
    tick();
    in_.cycle_late = false;
    run(0.1);
  }
  EXPECT_EQ(sup_.state(), State::kNormal);  // 4 late cycles in a window: tolerated
  run(1.0);                                 // they age out of the window
  EXPECT_EQ(sup_.state(), State::kNormal);
  in_.cycle_late = true;
  tick();  // one more, alone in the window
  in_.cycle_late = false;
  EXPECT_EQ(sup_.state(), State::kNormal);
  run(1.0);
  for (std::uint32_t i = 0; i < timeouts_.late_cycles_limit; ++i) {
    in_.cycle_late = true;
    tick();
  }
  in_.cycle_late = false;
  EXPECT_EQ(sup_.state(), State::kStopping);
  EXPECT_EQ(sup_.reason(), Reason::kLoopOverruns);
}

TEST(SupervisorLateWindow, TheWindowIsTheLastNCycles) {
  Timeouts t;
  t.late_cycles_window = 2;
  t.late_cycles_limit = 2;
  Supervisor sup(Limits{}, t);
  vehicle::VehicleFeedback fb{};
  fb.system.mode = Mode::kReady;
  Inputs in{};
  in.feedback = &fb;
  Request req{};
  double now = 0.0;
  const auto tick = [&](bool late) {
    now += kDt;
    fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
    in.cycle_late = late;
    return sup.step(in, req).state;
  };
  EXPECT_EQ(tick(false), State::kNormal);
  EXPECT_EQ(tick(true), State::kNormal);
  EXPECT_EQ(tick(false), State::kNormal);
  EXPECT_EQ(tick(true), State::kNormal);  // late, on time, late: one late in the last two
  EXPECT_NE(tick(true), State::kNormal);  // two in the last two
}

TEST(SupervisorLateWindow, AZeroWindowMeansOneCycle) {
  Timeouts t;
  t.late_cycles_window = 0;
  t.late_cycles_limit = 1;
  Supervisor sup(Limits{}, t);
  vehicle::VehicleFeedback fb{};
  fb.system.mode = Mode::kReady;
  Inputs in{};
  in.feedback = &fb;
  in.now_s = fb.wheel_rx_s = fb.system_rx_s = 1.0;
  EXPECT_EQ(sup.step(in, Request{}).state, State::kNormal);
  in.now_s = fb.wheel_rx_s = fb.system_rx_s = 1.01;
  in.cycle_late = true;
  EXPECT_EQ(sup.step(in, Request{}).reason, Reason::kLoopOverruns);
}

// Exact binary times: an input exactly `timeout` old is still fresh; older is stale.
TEST(SupervisorFreshness, BoundariesAreExact) {
  Timeouts t;
  t.lidar_s = 0.25;
  t.feedback_s = 0.25;
  t.system_state_s = 0.5;
  const auto state_at = [&](double lidar_last, double now) {
    Supervisor sup(Limits{}, t);
    vehicle::VehicleFeedback fb{};
    fb.system.mode = Mode::kReady;
    Inputs in{};
    in.feedback = &fb;
    in.lidars[0].required = true;
    in.lidars[0].last_s = lidar_last;
    fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
    return sup.step(in, Request{}).reason;
  };
  EXPECT_EQ(state_at(0.75, 1.0), Reason::kNone);      // 0.25 old: fresh
  EXPECT_EQ(state_at(0.5, 1.0), Reason::kLidarLost);  // 0.5 old: stale
  EXPECT_EQ(state_at(0.0, 0.125), Reason::kNone);     // received at t = 0 is received
  EXPECT_EQ(state_at(0.5, 0.625), Reason::kNone);
  EXPECT_EQ(state_at(-1.0, 0.625), Reason::kLidarLost);  // never received
  const auto feedback_at = [&](double wheel_age, double state_age) {
    Supervisor sup(Limits{}, t);
    vehicle::VehicleFeedback fb{};
    fb.system.mode = Mode::kReady;
    Inputs in{};
    in.feedback = &fb;
    fb.wheel_rx_s = fb.system_rx_s = in.now_s = 4.0;
    sup.step(in, Request{});
    in.now_s = 8.0;
    fb.wheel_rx_s = 8.0 - wheel_age;
    fb.system_rx_s = 8.0 - state_age;
    return sup.step(in, Request{}).reason;
  };
  EXPECT_EQ(feedback_at(0.25, 0.5), Reason::kNone);  // both exactly at their limits
  EXPECT_EQ(feedback_at(0.5, 0.5), Reason::kFeedbackLost);
  EXPECT_EQ(feedback_at(0.25, 1.0), Reason::kFeedbackLost);
}

TEST_F(SupervisorTest, PeopleCutTheSpeedAtOnce) {
  for (int which = 0; which < 2; ++which) {
    Supervisor sup(limits_, timeouts_);
    vehicle::VehicleFeedback fb{};
    fb.system.mode = Mode::kReady;
    Inputs in{};
    in.feedback = &fb;
    Request req{};
    req.engage = true;
    req.motion = true;
    req.speed_mps = 1.0;
    double now = 0.0;
    Output out;
    for (int i = 0; i < 300; ++i) {
      now += kDt;
      fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
      out = sup.step(in, req);
      if (out.commands.heartbeat.enable) fb.system.mode = Mode::kActive;
      fb.wheel.speed_mps = out.commands.drive.speed_mps;
    }
    ASSERT_NEAR(out.commands.drive.speed_mps, 1.0, 1e-9);
    if (which == 0) fb.system.estop = true;
    if (which == 1) fb.system.override_active = true;
    now += kDt;
    fb.wheel_rx_s = fb.system_rx_s = in.now_s = now;
    out = sup.step(in, req);
    EXPECT_EQ(out.commands.drive.speed_mps, 0.0) << which;
    EXPECT_EQ(out.commands.drive.brake_ratio, 1.0) << which;
  }
}

TEST_F(SupervisorTest, ShutdownStopsTheTruck) {
  drive(1.0);
  in_.shutdown = true;
  Output out = tick();
  EXPECT_EQ(out.reason, Reason::kShutdown);
  EXPECT_EQ(out.commands.heartbeat.state, vehicle::ControllerState::kStopping);
  out = run(2.0);
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_FALSE(out.commands.heartbeat.enable);
  in_.reset_requested = true;  // shutting down: never cleared
  EXPECT_EQ(tick().state, State::kLatched);
}

TEST_F(SupervisorTest, FirstReasonIsKept) {
  drive(1.0);
  in_.command_source.required = true;  // never received
  tick();
  in_.estop_pressed = true;
  const Output out = tick();
  EXPECT_EQ(out.reason, Reason::kCommandSourceLost);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);  // but the e-stop still cuts speed at once
}

TEST_F(SupervisorTest, WheelReportsWithoutSystemStateDoNotStart) {
  now_ += kDt;
  feedback_.wheel_rx_s = now_;  // no system state ever
  in_.now_s = now_;
  in_.feedback = &feedback_;
  EXPECT_EQ(sup_.step(in_, request_).reason, Reason::kStartup);
  EXPECT_EQ(sup_.state(), State::kLatched);
}

TEST_F(SupervisorTest, LosingTheFeedbackSourceAfterStartIsLost) {
  tick();
  request_.motion = true;
  request_.speed_mps = 0.5;
  run(0.5);  // moving, still within the start-up grace
  ASSERT_EQ(sup_.state(), State::kNormal);
  in_.feedback = nullptr;  // within the start-up grace, but already started
  in_.now_s = now_ + kDt;
  const Output out = sup_.step(in_, request_);
  EXPECT_EQ(out.state, State::kStopping);
  EXPECT_EQ(out.reason, Reason::kFeedbackLost);
}

TEST_F(SupervisorTest, ReversingDeceleratesThroughZeroThenAccelerates) {
  drive(0.5);
  request_.speed_mps = -0.5;
  Output out = tick();
  // Slowing towards the new direction uses the deceleration limit until zero ...
  EXPECT_NEAR(signed_speed(out), 0.5 - limits_.max_decel_mps2 * kDt, 1e-9);
  out = run(3.0);
  EXPECT_NEAR(signed_speed(out), -0.5, 1e-9);  // ... and ends in reverse at the requested speed
}

TEST_F(SupervisorTest, TruckManualWhileStoppingIsNotEnabled) {
  drive(0.5);
  follow_truck_ = false;
  feedback_.system.mode = Mode::kManual;
  const Output out = tick();
  EXPECT_EQ(out.state, State::kStopping);
  EXPECT_FALSE(out.commands.heartbeat.enable);
}

TEST_F(SupervisorTest, ResetRefusedWithoutFeedback) {
  drive(0.5);
  in_.estop_pressed = true;
  run(0.5);
  ASSERT_EQ(sup_.state(), State::kLatched);
  in_.estop_pressed = false;
  in_.feedback = nullptr;  // the truck went silent meanwhile
  in_.reset_requested = true;
  in_.now_s = now_ + kDt;
  const Output out = sup_.step(in_, request_);
  EXPECT_EQ(out.state, State::kLatched);
  EXPECT_EQ(out.reason, Reason::kEstop);  // the first cause stays reported
}

TEST_F(SupervisorTest, NullFeedbackIsLost) {
  in_.feedback = nullptr;
  in_.now_s = now_;
  EXPECT_EQ(sup_.step(in_, request_).reason, Reason::kStartup);
  in_.now_s = now_ + 5.0;
  EXPECT_EQ(sup_.step(in_, request_).state, State::kLatched);
}

// Limits are exact at their documented boundaries: mast motion is refused only while faster than
// mast_motion_max_speed_mps, driving with a load only above travel_height_m and from
// load_present_kg on, and a controlled stop is complete only below standstill_mps.
TEST_F(SupervisorTest, LimitBoundariesAreExact) {
  tick();
  follow_truck_ = false;
  request_.lift_mps = 0.2;
  feedback_.wheel.speed_mps = limits_.mast_motion_max_speed_mps;  // at the limit: allowed
  Output out = tick();
  EXPECT_FALSE(out.mast_inhibited);
  EXPECT_DOUBLE_EQ(out.commands.mast.lift_velocity_mps, 0.2);
  feedback_.wheel.speed_mps = -limits_.mast_motion_max_speed_mps - 0.01;  // faster: inhibited
  out = tick();
  EXPECT_TRUE(out.mast_inhibited);
  EXPECT_EQ(out.commands.mast.lift_velocity_mps, 0.0);
  feedback_.wheel.speed_mps = 0.0;
  request_.lift_mps = 0.0;

  request_.motion = true;
  request_.speed_mps = 1.0;
  in_.load_mass_kg = limits_.load_present_kg;
  feedback_.mast.height_m = limits_.travel_height_m;  // a load at travel height may drive
  out = tick();
  EXPECT_NEAR(out.commands.drive.speed_mps, limits_.max_accel_mps2 * kDt, 1e-12);
  EXPECT_FALSE(out.speed_limited);
  feedback_.mast.height_m = limits_.travel_height_m + 0.01;  // above it: no driving
  out = run(0.5);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_TRUE(out.speed_limited);
  in_.load_mass_kg = limits_.load_present_kg - 0.5;  // lighter than a load: empty tines
  out = tick();
  EXPECT_NEAR(out.commands.drive.speed_mps, limits_.max_accel_mps2 * kDt, 1e-12);
  EXPECT_FALSE(out.speed_limited);
  in_.load_mass_kg = 0.0;
  feedback_.mast.height_m = 0.1;

  // The truck still reports exactly standstill_mps after the commanded speed reached 0: the stop
  // is not complete (still kStopping, enable kept); below it, the stop latches.
  in_.estop_pressed = true;
  feedback_.wheel.speed_mps = limits_.standstill_mps;
  out = run(0.2);
  EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
  EXPECT_EQ(out.state, State::kStopping);
  feedback_.wheel.speed_mps = -limits_.standstill_mps;
  EXPECT_EQ(tick().state, State::kStopping);
  feedback_.wheel.speed_mps = limits_.standstill_mps * 0.5;
  EXPECT_EQ(tick().state, State::kLatched);
}

// speed_limited (and the clamped() count) says whether any part of the request was changed: speed,
// steering angle, lift (rate or range) or tilt.
TEST_F(SupervisorTest, SpeedLimitedFlagsEveryClampedPartOfTheRequest) {
  tick();
  request_.motion = true;
  request_.speed_mps = 0.1;
  request_.steer_rad = 0.5;
  request_.lift_mps = 0.1;
  request_.tilt_rad = 0.05;
  const std::uint64_t before = sup_.clamped();
  EXPECT_FALSE(tick().speed_limited);  // all within the limits
  EXPECT_EQ(sup_.clamped(), before);
  request_.steer_rad = limits_.max_steer_rad + 0.1;
  EXPECT_TRUE(tick().speed_limited);
  EXPECT_EQ(sup_.clamped(), before + 1);
  request_.steer_rad = -limits_.max_steer_rad - 0.1;
  EXPECT_TRUE(tick().speed_limited);
  request_.steer_rad = 0.5;
  EXPECT_FALSE(tick().speed_limited);
  request_.lift_mps = limits_.max_lift_mps + 0.1;
  EXPECT_TRUE(tick().speed_limited);
  request_.lift_mps = 0.1;
  EXPECT_FALSE(tick().speed_limited);
  request_.tilt_rad = limits_.max_tilt_rad + 0.1;
  EXPECT_TRUE(tick().speed_limited);
  request_.tilt_rad = limits_.min_tilt_rad - 0.1;
  EXPECT_TRUE(tick().speed_limited);
  request_.tilt_rad = 0.05;
  EXPECT_FALSE(tick().speed_limited);
  EXPECT_EQ(sup_.clamped(), before + 5);
}

// A report whose rx time is 0 was never received (VehicleFeedback): it is not fresh even when the
// clock is still within its timeout of 0, so the start-up latch holds until both kinds arrived.
TEST(SupervisorStartup, NeverReceivedReportsAreNotFreshNearTimeZero) {
  const auto reason_at = [](double now, double wheel_rx, double system_rx) {
    Supervisor sup(Limits{}, Timeouts{});
    vehicle::VehicleFeedback fb{};
    fb.system.mode = Mode::kReady;
    Inputs in{};
    in.feedback = &fb;
    in.now_s = now;
    fb.wheel_rx_s = wheel_rx;
    fb.system_rx_s = system_rx;
    const Output out = sup.step(in, Request{});
    EXPECT_EQ(out.state, out.reason == Reason::kNone ? State::kNormal : State::kLatched);
    return out.reason;
  };
  EXPECT_EQ(reason_at(0.01, 0.0, 0.01), Reason::kStartup);  // no wheel report yet
  EXPECT_EQ(reason_at(0.05, 0.05, 0.0), Reason::kStartup);  // no system state yet
  EXPECT_EQ(reason_at(0.01, 0.0, 0.0), Reason::kStartup);
  EXPECT_EQ(reason_at(0.05, 0.05, 0.05), Reason::kNone);
}

// The ramps use the time between steps: none on the first step, the real gap on the next (also
// when the clock started at 0), at most 0.1 s after a long gap.
TEST(SupervisorTime, RampsUseTheElapsedTimeBoundedTo100ms) {
  const Limits limits{};
  Request req{};
  req.engage = true;
  req.motion = true;
  req.speed_mps = 1.0;
  req.steer_rad = 1.0;
  vehicle::VehicleFeedback fb{};
  fb.system.mode = Mode::kReady;
  Inputs in{};
  in.feedback = &fb;
  const auto step = [&](Supervisor& sup, double now, bool fresh = true) {
    in.now_s = now;
    if (fresh) fb.wheel_rx_s = fb.system_rx_s = now;
    return sup.step(in, req);
  };
  {
    Supervisor sup(limits, Timeouts{});
    Output out = step(sup, 5.0);  // the first step: no time has passed
    EXPECT_EQ(out.state, State::kNormal);
    EXPECT_EQ(out.commands.drive.speed_mps, 0.0);
    EXPECT_EQ(out.commands.steering.angle_rad, 0.0);
    out = step(sup, 5.5);  // 0.5 s later: ramps as if 0.1 s had passed
    EXPECT_NEAR(out.commands.drive.speed_mps, limits.max_accel_mps2 * 0.1, 1e-12);
    EXPECT_NEAR(out.commands.steering.angle_rad, limits.max_steer_rate_radps * 0.1, 1e-12);
    out = step(sup, 5.525);
    EXPECT_NEAR(out.commands.drive.speed_mps, limits.max_accel_mps2 * 0.125, 1e-12);
  }
  {
    Supervisor sup(limits, Timeouts{});
    fb.wheel_rx_s = fb.system_rx_s = 0.0;
    Output out = step(sup, 0.0, false);  // a clock that starts at 0: nothing received yet
    EXPECT_EQ(out.reason, Reason::kStartup);
    out = step(sup, 0.01);
    EXPECT_EQ(out.state, State::kNormal);
    EXPECT_NEAR(out.commands.drive.speed_mps, limits.max_accel_mps2 * 0.01, 1e-12);
  }
}

// After an enable edge towards a truck that stays READY, the enable is held on every tick for
// exactly 0.3 s (0.5 - 0.2 == 0.3 in binary), then one 0, then a new edge.
TEST(SupervisorEnableEdge, HeldExactlyTheRetryTimeThenRetried) {
  Supervisor sup(Limits{}, Timeouts{});
  vehicle::VehicleFeedback fb{};
  fb.system.mode = Mode::kReady;  // never becomes ACTIVE
  Inputs in{};
  in.feedback = &fb;
  Request req{};
  req.engage = true;
  const auto enable_at = [&](double now) {
    in.now_s = fb.wheel_rx_s = fb.system_rx_s = now;
    const Output out = sup.step(in, req);
    EXPECT_EQ(out.state, State::kNormal);
    return out.commands.heartbeat.enable;
  };
  EXPECT_TRUE(enable_at(0.2));  // the edge
  for (int k = 1; k < 30; ++k) EXPECT_TRUE(enable_at(0.2 + 0.01 * k)) << k;
  EXPECT_TRUE(enable_at(0.5));    // exactly 0.3 s after the edge: still held
  EXPECT_FALSE(enable_at(0.51));  // the truck did not take it: one 0 ...
  EXPECT_TRUE(enable_at(0.52));   // ... and a new edge
  EXPECT_TRUE(enable_at(0.53));
}

TEST_F(SupervisorTest, EnableHeldOnEveryTickWhileActive) {
  tick();
  for (int i = 0; i < 200; ++i) {
    const Output out = tick();
    ASSERT_TRUE(out.commands.heartbeat.enable) << i;
    ASSERT_TRUE(out.relay_enable) << i;
  }
  EXPECT_EQ(feedback_.system.mode, Mode::kActive);
}

TEST(SupervisorWhitelist, OnlyCommandFramesMayBeSent) {
  EXPECT_TRUE(Supervisor::transmit_allowed(vehicle::SteeringCommand::kId));
  EXPECT_TRUE(Supervisor::transmit_allowed(vehicle::DriveCommand::kId));
  EXPECT_TRUE(Supervisor::transmit_allowed(vehicle::MastCommand::kId));
  EXPECT_TRUE(Supervisor::transmit_allowed(vehicle::ControllerHeartbeat::kId));
  EXPECT_FALSE(Supervisor::transmit_allowed(vehicle::WheelReport::kId));
  EXPECT_FALSE(Supervisor::transmit_allowed(vehicle::SystemState::kId));
  EXPECT_FALSE(Supervisor::transmit_allowed(0x000));
  EXPECT_FALSE(Supervisor::transmit_allowed(0x7FF));
}

TEST(SupervisorNames, EveryReasonAndStateHasAName) {
  for (int r = 0; r <= static_cast<int>(Reason::kShutdown); ++r) {
    EXPECT_STRNE(to_string(static_cast<Reason>(r)), "unknown") << r;
  }
  EXPECT_STREQ(to_string(static_cast<Reason>(200)), "unknown");
  EXPECT_STREQ(to_string(State::kNormal), "normal");
  EXPECT_STREQ(to_string(State::kStopping), "stopping");
  EXPECT_STREQ(to_string(State::kLatched), "latched");
  EXPECT_STREQ(to_string(static_cast<State>(9)), "unknown");
}

}  // namespace
}  // namespace forklift::safety
