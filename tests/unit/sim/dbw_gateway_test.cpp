#include "sim/dbw_gateway.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "core/alloc_counter.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/codec.hpp"

namespace forklift::sim {
namespace {

using vehicle::Mode;
using vehicle::Reason;

// The daemon's side written out by hand, so a test controls every bit, counter and CRC.
struct Controller {
  bool enable = false;
  bool clear = false;
  vehicle::ControllerState state = vehicle::ControllerState::kRunning;
  double steering_rad = 0.0;
  vehicle::Direction direction = vehicle::Direction::kForward;
  double speed_mps = 0.0;
  double brake = 0.0;
  bool mast_enable = true;
  double lift_mps = 0.0;
  double tilt_rad = 0.0;
  vehicle::RollingCounter steering_counter;
  vehicle::RollingCounter drive_counter;
  vehicle::RollingCounter mast_counter;
  vehicle::RollingCounter heartbeat_counter;

  [[nodiscard]] vehicle::DriveCommand drive() const {
    vehicle::DriveCommand m;
    m.enable = enable;
    m.clear = clear;
    m.direction = direction;
    m.speed_mps = speed_mps;
    m.brake_ratio = brake;
    return m;
  }

  std::array<hal::CanFrame, 4> frames() {
    vehicle::SteeringCommand steering;
    steering.enable = enable;
    steering.clear = clear;
    steering.angle_rad = steering_rad;
    vehicle::MastCommand mast;
    mast.enable = enable && mast_enable;
    mast.clear = clear;
    mast.lift_velocity_mps = lift_mps;
    mast.tilt_angle_rad = tilt_rad;
    vehicle::ControllerHeartbeat heartbeat;
    heartbeat.enable = enable;
    heartbeat.clear = clear;
    heartbeat.state = state;
    // Setpoints first, the heartbeat (which carries the enable edge) last, as the daemon does.
    return {vehicle::encode(steering, steering_counter.next()),
            vehicle::encode(drive(), drive_counter.next()),
            vehicle::encode(mast, mast_counter.next()),
            vehicle::encode(heartbeat, heartbeat_counter.next())};
  }
};

struct Received {
  double t_s;
  hal::CanFrame frame;
};

// A controller endpoint and the truck's endpoint on the fake bus, in lock-step on a virtual clock.
class Rig {
 public:
  explicit Rig(double step_hz = 100.0, DbwGatewayParams params = {})
      : period_s_(1.0 / step_hz),
        send_every_(static_cast<int>(std::lround(step_hz / 100.0))),
        gateway_(*truck_, params, model_) {}

  // One gateway step; the controller sends its four frames at 100 Hz when `sending`. Returns the
  // heap allocations the gateway's step made.
  std::uint64_t cycle() {
    now_s_ = static_cast<double>(tick_) * period_s_;
    clock_.set(now_s_);
    if (sending && tick_ % send_every_ == 0) {
      for (const hal::CanFrame& f : ctl.frames()) send(f);
    }
    const std::uint64_t before = core::alloc_counter::thread_count();
    {
      const core::alloc_counter::ScopedCounting counting;
      gateway_.step(now_s_);
    }
    const std::uint64_t allocations = core::alloc_counter::thread_count() - before;
    for (;;) {
      auto r = controller_->receive();
      if (!r.ok() || !r->has_value()) break;
      if ((*r)->type == hal::CanEvent::Type::kFrame) feedback.push_back({now_s_, (*r)->frame});
    }
    ++tick_;
    return allocations;
  }
  void run(double duration_s) {
    const long steps = std::lround(duration_s / period_s_);
    for (long i = 0; i < steps; ++i) cycle();
  }
  // Enable low for 5 commands, then high: the edge.
  void enable_edge() {
    ctl.enable = false;
    run(0.05);
    ctl.enable = true;
    run(0.01);
  }
  void send(const hal::CanFrame& frame) { ASSERT_TRUE(controller_->send(frame).ok()); }

  // The last SystemState the truck sent.
  [[nodiscard]] std::optional<vehicle::SystemState> last_system_state() const {
    for (auto it = feedback.rbegin(); it != feedback.rend(); ++it) {
      if (it->frame.id != vehicle::SystemState::kId) continue;
      auto m = vehicle::decode(it->frame);
      if (m.ok()) return std::get<vehicle::SystemState>(*m);
    }
    return std::nullopt;
  }

  [[nodiscard]] const DbwGatewayStatus& status() const { return gateway_.status(); }
  [[nodiscard]] const ForkliftState& truck() const { return model_.state(); }
  [[nodiscard]] double now() const { return now_s_; }
  DbwGateway& gateway() { return gateway_; }
  hal::FakeCanBus& bus() { return bus_; }

  Controller ctl;
  bool sending = true;
  std::vector<Received> feedback;

 private:
  double period_s_;
  int send_every_;
  long tick_ = 0;
  double now_s_ = 0.0;
  hal::VirtualClock clock_;
  hal::FakeCanBus bus_{clock_};
  std::unique_ptr<hal::CanBus> controller_ = bus_.connect("forkliftd");
  std::unique_ptr<hal::CanBus> truck_ = bus_.connect("sim:truck");
  ForkliftModel model_{ForkliftModelParams{}, 1};
  DbwGateway gateway_;
};

// Reaction time of the docs: the 100 ms timeout plus one step, then the controlled stop.
double stopping_distance(double speed_mps) {
  const ForkliftModelParams p;
  const DbwGatewayParams g;
  return speed_mps * (g.command_timeout_s + SimTruck::kStepPeriodS) +
         speed_mps * speed_mps / (2.0 * p.controlled_stop_decel_mps2);
}

TEST(DbwGateway, BootsReadyWithoutCommandsAndReportsWhy) {
  Rig rig;
  rig.sending = false;
  rig.run(0.2);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kCommandTimeout);
  EXPECT_TRUE(rig.status().filters_installed);
  const auto state = rig.last_system_state();
  ASSERT_TRUE(state.has_value());
  EXPECT_EQ(state->mode, Mode::kReady);
  EXPECT_EQ(state->reason, Reason::kCommandTimeout);
  EXPECT_NEAR(state->last_command_age_s, 65.535, 1e-9);  // none seen
}

TEST(DbwGateway, EnableHeldHighFromTheStartNeedsAnEdge) {
  Rig rig;
  rig.ctl.enable = true;
  rig.ctl.speed_mps = 1.0;
  rig.run(1.0);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kWaitEnableEdge);
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
  EXPECT_EQ(rig.status().activations, 0U);
  EXPECT_EQ(rig.last_system_state()->reason, Reason::kWaitEnableEdge);

  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kActive);
  EXPECT_EQ(rig.status().reason, Reason::kNone);
  EXPECT_EQ(rig.status().activations, 1U);
  rig.run(1.0);
  EXPECT_GT(rig.truck().speed_mps, 0.5);
  EXPECT_EQ(rig.last_system_state()->mode, Mode::kActive);
}

TEST(DbwGateway, ValidCommandsDriveSteerAndMoveTheMast) {
  Rig rig;
  rig.enable_edge();
  ASSERT_EQ(rig.status().mode, Mode::kActive);
  rig.ctl.speed_mps = 1.0;
  rig.ctl.steering_rad = 0.2;
  rig.ctl.lift_mps = 0.3;
  rig.ctl.tilt_rad = -0.05;
  rig.run(3.0);
  const ForkliftState& s = rig.truck();
  EXPECT_NEAR(s.speed_mps, 1.0, 0.01);
  EXPECT_NEAR(s.steering_angle_rad, 0.2, 1e-4);
  EXPECT_GT(s.x_m, 1.5);
  EXPECT_GT(s.yaw_rad, 0.1);  // positive steering turns left
  EXPECT_GT(s.y_m, 0.0);
  EXPECT_NEAR(s.mast_height_m, 0.05 + 0.3 * 3.0, 0.01);
  EXPECT_NEAR(s.tilt_rad, -0.05, 1e-4);

  // The reports carry the truck's state.
  std::optional<vehicle::WheelReport> wheel;
  std::optional<vehicle::SteeringReport> steering;
  std::optional<vehicle::MastReport> mast;
  for (const Received& r : rig.feedback) {
    auto m = vehicle::decode(r.frame);
    ASSERT_TRUE(m.ok());
    if (auto* w = std::get_if<vehicle::WheelReport>(&*m)) wheel = *w;
    if (auto* st = std::get_if<vehicle::SteeringReport>(&*m)) steering = *st;
    if (auto* ma = std::get_if<vehicle::MastReport>(&*m)) mast = *ma;
  }
  ASSERT_TRUE(wheel && steering && mast);
  EXPECT_NEAR(wheel->speed_mps, s.speed_mps, 0.001);
  EXPECT_EQ(wheel->encoder_ticks, static_cast<std::uint32_t>(s.encoder_count));
  EXPECT_NEAR(steering->angle_rad, s.steering_angle_rad, 1e-4);
  EXPECT_NEAR(steering->commanded_angle_rad, 0.2, 1e-4);
  EXPECT_NEAR(mast->height_m, s.mast_height_m, 0.3 * 0.02 + 0.001);  // 50 Hz report
  EXPECT_NEAR(mast->lift_velocity_mps, 0.3, 0.001);
}

TEST(DbwGateway, ReverseAndBrakeCommandsAreApplied) {
  Rig rig;
  rig.enable_edge();
  rig.ctl.direction = vehicle::Direction::kReverse;
  rig.ctl.speed_mps = 1.0;
  rig.run(4.0);
  EXPECT_NEAR(rig.truck().speed_mps, -1.0, 0.01);
  rig.ctl.brake = 1.0;
  rig.run(0.1);
  EXPECT_TRUE(rig.status().braking);
  EXPECT_EQ(rig.status().mode, Mode::kActive);
  rig.run(1.0);
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
}

TEST(DbwGateway, BadCrcIsRejectedAndCounted) {
  Rig rig;
  rig.ctl.speed_mps = 0.5;
  rig.enable_edge();
  rig.run(0.5);
  ASSERT_EQ(rig.status().mode, Mode::kActive);

  vehicle::DriveCommand fast = rig.ctl.drive();
  fast.speed_mps = 3.0;
  hal::CanFrame frame = vehicle::encode(fast, rig.ctl.drive_counter.next());
  frame.data[7] ^= 0x01;
  rig.send(frame);
  rig.sending = false;  // only the bad frame this cycle
  rig.cycle();
  rig.sending = true;
  EXPECT_EQ(rig.status().rejected_bad_crc, 1U);
  EXPECT_DOUBLE_EQ(rig.status().drive.speed_mps, 0.5);
  EXPECT_EQ(rig.status().mode, Mode::kActive);  // one bad frame is tolerated
  EXPECT_EQ(rig.status().invalid_score, 1U);
  rig.run(0.1);
  EXPECT_EQ(rig.status().invalid_score, 0U);  // leaks away with valid frames
  EXPECT_LT(rig.truck().speed_mps, 0.51);
}

TEST(DbwGateway, RepeatedCounterIsRejectedAndCounted) {
  Rig rig;
  rig.ctl.speed_mps = 0.5;
  rig.enable_edge();
  rig.run(0.5);
  ASSERT_EQ(rig.status().mode, Mode::kActive);

  const std::uint8_t counter = rig.ctl.drive_counter.next();
  rig.send(vehicle::encode(rig.ctl.drive(), counter));
  vehicle::DriveCommand replay = rig.ctl.drive();
  replay.speed_mps = 2.0;
  rig.send(vehicle::encode(replay, counter));  // valid CRC, same counter
  rig.sending = false;
  rig.cycle();
  rig.sending = true;
  EXPECT_EQ(rig.status().rejected_repeated_counter, 1U);
  EXPECT_EQ(rig.status().rejected_bad_crc, 0U);
  EXPECT_DOUBLE_EQ(rig.status().drive.speed_mps, 0.5);
  EXPECT_EQ(rig.status().mode, Mode::kActive);
}

TEST(DbwGateway, ABurstOfBadFramesDropsActive) {
  Rig rig;
  rig.enable_edge();
  ASSERT_EQ(rig.status().mode, Mode::kActive);
  const std::uint8_t counter = rig.ctl.steering_counter.next();
  vehicle::SteeringCommand steering;
  steering.enable = true;
  rig.send(vehicle::encode(steering, counter));
  for (int i = 0; i < 5; ++i) rig.send(vehicle::encode(steering, counter));  // stuck sender
  rig.sending = false;
  rig.cycle();
  EXPECT_EQ(rig.status().rejected_repeated_counter, 5U);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kBadCounter);
  EXPECT_EQ(rig.status().invalid_trips, 1U);
}

TEST(DbwGateway, CorruptedBusNeverActivates) {
  Rig rig;
  rig.bus().set_corrupt_probability(hal::FakeCanBus::kBusWide, 1.0);
  rig.ctl.enable = true;
  rig.run(0.2);
  rig.enable_edge();
  rig.run(0.2);
  EXPECT_EQ(rig.status().activations, 0U);
  EXPECT_EQ(rig.status().commands_accepted, 0U);
  EXPECT_GT(rig.status().rejected_bad_crc + rig.status().rejected_malformed, 100U);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kCommandTimeout);
}

// Drive at `speed`, go silent, and check the reaction the docs promise.
void check_timeout_stop(double speed_mps) {
  Rig rig;
  rig.ctl.speed_mps = speed_mps;
  rig.enable_edge();
  rig.run(8.0);
  ASSERT_EQ(rig.status().mode, Mode::kActive);
  ASSERT_NEAR(rig.truck().speed_mps, speed_mps, 1e-3);
  const double v = rig.truck().speed_mps;
  const double last_command_s = rig.now();
  const double odometer_at_last_command = rig.truck().odometer_m;
  const std::size_t reports_before = rig.feedback.size();

  rig.sending = false;
  rig.run(4.0);

  const DbwGatewayStatus& st = rig.status();
  EXPECT_EQ(st.mode, Mode::kReady);
  EXPECT_EQ(st.reason, Reason::kCommandTimeout);
  EXPECT_EQ(st.timeouts, 1U);
  EXPECT_FALSE(st.applied.enabled);
  // Brake applied no later than the timeout plus one step.
  EXPECT_GE(st.stop_started_s - last_command_s, 0.1 - 1e-9);
  EXPECT_LE(st.stop_started_s - last_command_s, 0.1 + SimTruck::kStepPeriodS + 1e-9);
  EXPECT_NEAR(st.stop_start_speed_mps, v, 1e-6);
  // Reported within the timeout plus one SystemState period (50 ms).
  double reported_s = -1.0;
  for (std::size_t i = reports_before; i < rig.feedback.size(); ++i) {
    const Received& r = rig.feedback[i];
    if (r.frame.id != vehicle::SystemState::kId) continue;
    auto m = vehicle::decode(r.frame);
    ASSERT_TRUE(m.ok());
    const auto& sys = std::get<vehicle::SystemState>(*m);
    if (sys.reason == Reason::kCommandTimeout) {
      EXPECT_EQ(sys.mode, Mode::kReady);
      reported_s = r.t_s;
      break;
    }
  }
  ASSERT_GT(reported_s, 0.0);
  EXPECT_LE(reported_s - last_command_s, 0.1 + 0.05 + 1e-9);
  // Standing still within the documented stopping distance.
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
  EXPECT_FALSE(std::isnan(st.standstill_s));
  const double travelled = rig.truck().odometer_m - odometer_at_last_command;
  EXPECT_LE(travelled, stopping_distance(speed_mps) + 1e-9);
  // ... and not implausibly short: the truck did roll through the reaction time.
  EXPECT_GE(travelled, v * 0.1 + v * v / (2.0 * 1.5) - 1e-9);

  // Commands return with enable still high: no restart without a new edge.
  rig.sending = true;
  rig.run(0.5);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kCommandTimeout);
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kActive);
  EXPECT_EQ(rig.status().activations, 2U);
  rig.run(1.0);
  EXPECT_GT(rig.truck().speed_mps, 0.1);
}

TEST(DbwGateway, CommandTimeoutStopsTheTruckFromHalfAMetrePerSecond) {
  EXPECT_NEAR(stopping_distance(0.5), 0.5 * 0.11 + 0.25 / 3.0, 1e-12);  // 0.138 m, docs figure
  check_timeout_stop(0.5);
}

TEST(DbwGateway, CommandTimeoutStopsTheTruckFromMaximumSpeed) {
  EXPECT_NEAR(stopping_distance(2.0), 2.0 * 0.11 + 4.0 / 3.0, 1e-12);  // 1.553 m, docs figure
  check_timeout_stop(ForkliftModelParams{}.max_forward_speed_mps);
}

TEST(DbwGateway, OneSilentStreamTimesOutToo) {
  Rig rig;
  rig.ctl.speed_mps = 0.5;
  rig.enable_edge();
  rig.run(2.0);
  ASSERT_EQ(rig.status().mode, Mode::kActive);
  // Only the heartbeat keeps coming: the setpoints are stale.
  rig.sending = false;
  for (int i = 0; i < 20; ++i) {
    vehicle::ControllerHeartbeat hb;
    hb.enable = true;
    hb.state = vehicle::ControllerState::kRunning;
    rig.send(vehicle::encode(hb, rig.ctl.heartbeat_counter.next()));
    rig.cycle();
  }
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kCommandTimeout);
}

TEST(DbwGateway, HeartbeatDisableStopsAndTheNextEnableReactivates) {
  Rig rig;
  rig.ctl.speed_mps = 1.0;
  rig.enable_edge();
  rig.run(2.0);
  rig.ctl.enable = false;
  rig.run(0.02);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kWaitEnableEdge);
  EXPECT_TRUE(rig.status().braking);
  EXPECT_TRUE(rig.status().enable_armed);
  rig.run(2.0);
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
  rig.ctl.enable = true;
  rig.run(0.01);
  EXPECT_EQ(rig.status().mode, Mode::kActive);
}

TEST(DbwGateway, EdgeWithAMissingStreamDoesNotActivate) {
  Rig rig;
  rig.sending = false;
  for (const bool enable : {false, false, true, true}) {
    vehicle::ControllerHeartbeat hb;
    hb.enable = enable;
    rig.send(vehicle::encode(hb, rig.ctl.heartbeat_counter.next()));
    rig.cycle();
  }
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kCommandTimeout);
  EXPECT_EQ(rig.status().activations, 0U);
}

TEST(DbwGateway, EstopBrakesHardAndNeedsAFreshEdge) {
  Rig rig;
  rig.ctl.speed_mps = 2.0;
  rig.enable_edge();
  rig.run(8.0);
  rig.gateway().set_estop(true);
  rig.run(0.01);
  const double v = rig.truck().speed_mps;  // the brake acts from this step on
  EXPECT_EQ(rig.status().mode, Mode::kManual);
  EXPECT_EQ(rig.status().reason, Reason::kEstop);
  EXPECT_DOUBLE_EQ(rig.status().applied.brake, 1.0);
  const double start = rig.truck().odometer_m;
  rig.run(2.0);
  EXPECT_EQ(rig.truck().speed_mps, 0.0);
  EXPECT_NEAR(rig.truck().odometer_m - start, v * v / (2.0 * 2.5), 1e-9);
  EXPECT_TRUE(rig.last_system_state()->estop);

  rig.gateway().set_estop(false);
  rig.run(0.5);  // enable still high
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_EQ(rig.status().reason, Reason::kWaitEnableEdge);
  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kActive);
}

TEST(DbwGateway, OperatorOverrideLatchesUntilClear) {
  Rig rig;
  rig.enable_edge();
  rig.gateway().set_operator_override(true);
  rig.run(0.1);
  EXPECT_EQ(rig.status().mode, Mode::kManual);
  EXPECT_EQ(rig.status().reason, Reason::kOverrideActive);
  rig.gateway().set_operator_override(false);
  rig.run(0.1);
  EXPECT_EQ(rig.status().reason, Reason::kOverrideLatched);
  EXPECT_TRUE(rig.last_system_state()->override_latched);
  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kManual);  // an edge does not clear

  rig.ctl.enable = false;
  rig.ctl.clear = true;
  rig.run(0.02);
  rig.ctl.clear = false;
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  EXPECT_FALSE(rig.status().override_latched);
  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kActive);
}

TEST(DbwGateway, ActuatorFaultNeedsTheCauseGoneAndAClear) {
  Rig rig;
  rig.enable_edge();
  rig.gateway().set_actuator_fault(true);
  rig.run(0.05);
  EXPECT_EQ(rig.status().mode, Mode::kFault);
  EXPECT_EQ(rig.status().reason, Reason::kActuatorFault);
  rig.ctl.enable = false;
  rig.ctl.clear = true;
  rig.run(0.05);  // clear while the fault is present: no effect
  EXPECT_EQ(rig.status().mode, Mode::kFault);
  rig.gateway().set_actuator_fault(false);
  rig.run(0.05);
  EXPECT_EQ(rig.status().mode, Mode::kReady);
  rig.ctl.clear = false;
  rig.enable_edge();
  EXPECT_EQ(rig.status().mode, Mode::kActive);
}

TEST(DbwGateway, ManualKeyTakesTheTruck) {
  Rig rig;
  rig.enable_edge();
  rig.gateway().set_manual_mode(true);
  rig.run(0.01);
  EXPECT_EQ(rig.status().mode, Mode::kManual);
  EXPECT_EQ(rig.status().reason, Reason::kManualMode);
  EXPECT_FALSE(rig.status().applied.enabled);
}

// Per id: how many frames, the spacing between them, and that each counter is the previous + 1.
void check_feedback_rates(double step_hz) {
  Rig rig(step_hz);
  rig.run(1.0);
  std::map<std::uint32_t, std::vector<Received>> by_id;
  for (const Received& r : rig.feedback) by_id[r.frame.id].push_back(r);
  ASSERT_EQ(by_id.size(), 5U);
  for (const auto& [id, frames] : by_id) {
    const vehicle::MessageInfo* info = vehicle::find_message(id);
    ASSERT_NE(info, nullptr) << id;
    ASSERT_GT(info->cycle_ms, 0) << id;
    const double period = info->cycle_ms / 1000.0;
    EXPECT_EQ(frames.size(), static_cast<std::size_t>(std::lround(1.0 / period))) << id;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      auto m = vehicle::decode(frames[i].frame);
      ASSERT_TRUE(m.ok()) << id;
      EXPECT_EQ(vehicle::message_counter(*m), i % 16) << id;
      if (i > 0) {
        EXPECT_NEAR(frames[i].t_s - frames[i - 1].t_s, period, 1e-9) << id;
      }
    }
  }
  // The DBC's rates, spelled out.
  EXPECT_EQ(by_id[vehicle::WheelReport::kId].size(), 100U);
  EXPECT_EQ(by_id[vehicle::MastReport::kId].size(), 50U);
  EXPECT_EQ(by_id[vehicle::SystemState::kId].size(), 20U);
  EXPECT_EQ(rig.status().send_failures, 0U);
}

TEST(DbwGateway, FeedbackFramesFollowTheDbcCycleTimesAt100Hz) {
  check_feedback_rates(100.0);
}
TEST(DbwGateway, FeedbackFramesFollowTheDbcCycleTimesAt200Hz) {
  check_feedback_rates(200.0);
}

TEST(DbwGateway, SystemStateCarriesTheCommandAge) {
  Rig rig;
  rig.enable_edge();
  rig.run(0.5);
  rig.sending = false;
  rig.run(0.06);
  const double age = rig.status().last_command_age_s;
  EXPECT_NEAR(age, 0.06, 1e-9);
  rig.run(0.05);
  const auto sys = rig.last_system_state();
  ASSERT_TRUE(sys.has_value());
  EXPECT_GT(sys->last_command_age_s, 0.0);
  EXPECT_LE(sys->last_command_age_s, 0.11);
}

TEST(DbwGateway, StepDoesNotAllocate) {
  Rig rig;
  std::uint64_t allocations = rig.cycle();  // the first step sets the time base
  rig.ctl.speed_mps = 1.0;
  rig.ctl.steering_rad = 0.3;
  rig.enable_edge();
  for (int i = 0; i < 300; ++i) allocations += rig.cycle();  // driving, all frames flowing
  rig.sending = false;
  for (int i = 0; i < 300; ++i) allocations += rig.cycle();  // timeout and stop
  EXPECT_EQ(rig.status().timeouts, 1U);
  EXPECT_EQ(allocations, 0U);
}

TEST(SimTruck, StartsAtTheConfiguredPoseAndAnswersOnTheBus) {
  hal::VirtualClock clock;
  hal::FakeCanBus bus(clock);
  auto controller = bus.connect("forkliftd");
  auto truck_end = bus.connect("sim:truck");
  SimTruckConfig config;
  config.start_x_m = 2.0;
  config.start_y_m = -1.0;
  config.start_yaw_rad = 0.5;
  SimTruck truck(*truck_end, config);
  EXPECT_DOUBLE_EQ(truck.state().x_m, 2.0);
  EXPECT_DOUBLE_EQ(truck.state().yaw_rad, 0.5);
  for (int i = 0; i < 10; ++i) {
    clock.set(i * SimTruck::kStepPeriodS);
    truck.step(clock.now());
  }
  int frames = 0;
  for (;;) {
    auto r = controller->receive();
    if (!r.ok() || !r->has_value()) break;
    ++frames;
  }
  EXPECT_EQ(frames, 10 * 3 + 5 + 2);  // 3 ids at 100 Hz, mast at 50 Hz, state at 20 Hz
  EXPECT_EQ(truck.status().mode, Mode::kReady);
}

}  // namespace
}  // namespace forklift::sim
