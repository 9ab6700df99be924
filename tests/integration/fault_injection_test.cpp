// Every device fault of the safety design, injected through the fake layer into the whole control
// loop in lock-step with the simulated truck on a virtual clock: the e-stop chain on a fake GPIO
// chip, the relay and beacon driven there, the mast sensor as a real libmodbus server on loopback
// read by the real poller, the tine LIDAR's scans, loop overruns and CAN bus-off. Each test asserts
// the reaction and its time bound on virtual time (docs/safety.md lists them).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <set>

#include "app/control_loop.hpp"
#include "core/alloc_counter.hpp"
#include "core/event_log.hpp"
#include "estop/estop_input.hpp"
#include "estop/safety_outputs.hpp"
#include "geometry/pose2.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/fake_gpio_chip.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "hal/linux/modbus_client_libmodbus.hpp"
#include "mast_sensor/poller.hpp"
#include "sim/sim_mast_sensor.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift {
namespace {

using geometry::kDegToRad;
constexpr double kTick = 0.01;     // the loop's period
constexpr double kScanDt = 0.025;  // 40 Hz
constexpr std::size_t kEstopLine = 0;
constexpr std::size_t kRelayLine = 1;
constexpr std::size_t kBeaconLine = 2;
constexpr std::size_t kHornLine = 3;

// The tine LIDAR's scans on virtual time: one every 25 ms while `scanning`.
class ScriptedLidars final : public app::LidarFeed {
 public:
  ScriptedLidars() { state_[app::kTineLidar].configured = true; }
  void poll(double now_s) override {
    app::LidarLoopState& tine = state_[app::kTineLidar];
    if (scanning && now_s >= next_scan_s_) {
      tine.last_arrival_s = now_s;
      ++tine.scans;
      next_scan_s_ = now_s + kScanDt - 1e-9;
    }
  }
  [[nodiscard]] const std::array<app::LidarLoopState, app::kMaxLidars>& loop_state()
      const override {
    return state_;
  }
  bool scanning = true;

 private:
  std::array<app::LidarLoopState, app::kMaxLidars> state_{};
  double next_scan_s_ = 0.0;
};

class FaultInjection : public ::testing::Test {
 protected:
  FaultInjection()
      : bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 3, .seed = 11}),
        daemon_ep_(bus_.connect("forkliftd")),
        truck_ep_(bus_.connect("truck")),
        monitor_ep_(bus_.connect("monitor")),
        truck_(*truck_ep_, sim::SimTruckConfig{.seed = 5}),
        link_(*daemon_ep_),
        estop_(gpio_, estop::EstopConfig{.line = kEstopLine,
                                         .polarity = estop::ChainPolarity::kClosedReadsHigh,
                                         .debounce = {}}),
        relay_(gpio_, kRelayLine, estop::RelayMode::kPulsed),
        beacon_(gpio_, kBeaconLine),
        horn_(gpio_, kHornLine) {
    gpio_.set_input(kEstopLine, true);  // the chain is closed: nobody on a button
  }

  static app::ControlLoopParams params() {
    app::ControlLoopParams p;
    p.limits.max_speed_mps = 4.0;  // the bench lets more through than the supervisor allows
    p.limits.max_steer_rad = 1.5;
    p.limits.max_lift_mps = 0.6;
    p.limits.max_tilt_rad = 0.2;
    p.safety_limits.max_speed_mps = {1.5, 0.5, 0.2};
    return p;
  }

  // Builds the loop; with `mast_sensor`, a simulated Modbus sensor module fed by the truck's mast
  // and the real poller on a libmodbus client, polled at 20 Hz of virtual time by run().
  void start(bool mast_sensor = false) {
    app::SafetyIo io{&estop_, &relay_, &beacon_, &horn_, nullptr};
    if (mast_sensor) {
      mast_values_ = sim::mast_values_from(truck_.state(), 0.0);
      auto server = sim::SimMastSensorServer::listen_tcp(
          sim::SimMastSensorConfig{}, [this] { return mast_values(); }, "127.0.0.1", 0);
      ASSERT_TRUE(server.ok()) << server.error().what;
      mast_server_ = std::move(server.value());
      auto url =
          hal::parse_modbus_url("modbus-tcp://127.0.0.1:" + std::to_string(mast_server_->port()) +
                                "?unit=1&timeout_ms=20");
      ASSERT_TRUE(url.ok());
      auto client = hal::LibmodbusClient::connect(url.value());
      ASSERT_TRUE(client.ok()) << client.error().what;
      modbus_ = std::move(client.value());
      poller_.emplace(*modbus_, clock_, mast_sensor::PollerConfig{});
      io.mast_sensor = &*poller_;
    }
    loop_.emplace(link_, params(), log_, &lidars_, io);
  }

  mast_sensor::MastValues mast_values() {
    const std::lock_guard<std::mutex> lock(mast_mutex_);
    return mast_values_;
  }

  // Advances the world by `seconds`: the truck steps every 5 ms, the loop every 10 ms, the mast
  // sensor is polled every 50 ms. `late` marks every loop tick of this stretch as an overrun.
  void run(double seconds, bool late = false) {
    const long ticks = std::lround(seconds / 0.005);
    for (long i = 0; i < ticks; ++i) {
      ++tick_;
      clock_.set(static_cast<double>(tick_) * 0.005);
      truck_.step(clock_.now());
      {
        const std::lock_guard<std::mutex> lock(mast_mutex_);
        mast_values_ = sim::mast_values_from(truck_.state(), 0.0);
      }
      if (poller_ && tick_ % 10 == 0) poller_->poll_once();
      if (tick_ % 2 == 0) {
        loop_->step(clock_.now(), static_cast<std::uint64_t>(tick_ / 2), late);
        max_sent_speed_ = std::max(max_sent_speed_, status().sent.drive.speed_mps);
      }
      drain();
    }
  }

  // Runs loop ticks until `done` holds; returns the virtual time it first held, or -1.
  template <class Done>
  double run_until(Done done, double limit_s) {
    for (int i = 0; i < static_cast<int>(std::lround(limit_s / kTick)); ++i) {
      run(kTick);
      if (done(status())) return clock_.now();
    }
    return -1.0;
  }

  // Everything sent on the bus: the daemon may only send the command frames of the DBC.
  void drain() {
    core::LogEvent ev;
    while (log_.pop(ev)) {
    }
    for (;;) {
      auto event = monitor_ep_->receive();
      if (!event.ok() || !event.value()) break;
      if (event.value()->type == hal::CanEvent::Type::kFrame) {
        ids_seen_.insert(event.value()->frame.id);
      }
    }
  }

  void push(control::OperatorCommand::Kind kind) {
    control::OperatorCommand c;
    c.kind = kind;
    ASSERT_TRUE(loop_->push_command(c));
  }
  void jog(double speed, double steer_deg, double duration,
           control::JogMode mode = control::JogMode::kTravel) {
    control::OperatorCommand c;
    c.kind = control::OperatorCommand::Kind::kJog;
    c.speed_mps = speed;
    c.steer_rad = steer_deg * kDegToRad;
    c.duration_s = duration;
    c.mode = mode;
    ASSERT_TRUE(loop_->push_command(c));
  }
  void mast(double lift_mps, double duration) {
    control::OperatorCommand c;
    c.kind = control::OperatorCommand::Kind::kMast;
    c.has_lift = true;
    c.lift_mps = lift_mps;
    c.duration_s = duration;
    ASSERT_TRUE(loop_->push_command(c));
  }
  void press_estop(bool pressed) { gpio_.set_input(kEstopLine, !pressed); }

  const app::LoopStatus& status() { return loop_->read_status(); }
  double speed() const { return truck_.state().speed_mps; }

  // Engaged and moving at about `speed` in the given mode.
  void drive(double speed_mps, control::JogMode mode = control::JogMode::kTravel) {
    run(1.0);
    ASSERT_EQ(status().safety_state, safety::State::kNormal);
    jog(speed_mps, 0.0, 20.0, mode);
    run(3.0);
    ASSERT_NEAR(speed(), speed_mps, 0.03);
  }

  hal::VirtualClock clock_;
  hal::FakeCanBus bus_;
  std::unique_ptr<hal::CanBus> daemon_ep_;
  std::unique_ptr<hal::CanBus> truck_ep_;
  std::unique_ptr<hal::CanBus> monitor_ep_;
  sim::SimTruck truck_;
  core::EventLog log_;
  vehicle::VehicleLink link_;
  hal::FakeGpioChip gpio_{4};
  estop::EstopInput estop_;
  estop::EnableRelay relay_;
  estop::OutputLine beacon_;
  estop::OutputLine horn_;
  ScriptedLidars lidars_;
  std::mutex mast_mutex_;
  mast_sensor::MastValues mast_values_{};
  std::unique_ptr<sim::SimMastSensorServer> mast_server_;
  std::unique_ptr<hal::LibmodbusClient> modbus_;
  std::optional<mast_sensor::MastSensorPoller> poller_;
  std::optional<app::ControlLoop> loop_;
  std::set<std::uint32_t> ids_seen_;
  double max_sent_speed_ = 0.0;
  long tick_ = 0;
};

TEST_F(FaultInjection, StartsWithTheRelayHeldBeaconOnAndAHornWarning) {
  start();
  // The e-stop input is not known for its release time: the supervisor waits, nothing latches.
  run(0.03);
  EXPECT_EQ(status().safety_reason, safety::Reason::kStartup);
  double engaged_at = run_until([](const app::LoopStatus& s) { return s.relay_enable; }, 1.0);
  ASSERT_GT(engaged_at, 0.0);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);  // no reset was needed
  EXPECT_TRUE(gpio_.output(kBeaconLine));
  EXPECT_TRUE(gpio_.output(kHornLine));  // the warning at engagement
  const std::size_t writes = gpio_.write_count(kRelayLine);
  run(0.1);
  EXPECT_GE(gpio_.write_count(kRelayLine) - writes, 9U);  // pulsed: toggled every tick
  run(0.6);
  EXPECT_FALSE(gpio_.output(kHornLine));  // horn_s = 0.5 s
  EXPECT_TRUE(gpio_.output(kBeaconLine));
}

TEST_F(FaultInjection, EstopPressedZeroSpeedNextTickRelayDroppedLatchedUntilReset) {
  start();
  drive(1.0);
  press_estop(true);
  run(kTick);  // the next tick
  const app::LoopStatus& s = status();
  EXPECT_EQ(s.safety_reason, safety::Reason::kEstop);
  EXPECT_DOUBLE_EQ(s.sent.drive.speed_mps, 0.0);
  EXPECT_GT(s.sent.drive.brake_ratio, 0.0);
  EXPECT_FALSE(s.relay_enable);
  EXPECT_FALSE(gpio_.output(kRelayLine));
  EXPECT_FALSE(gpio_.output(kBeaconLine));
  const std::size_t writes = gpio_.write_count(kRelayLine);
  run(2.0);
  EXPECT_EQ(gpio_.write_count(kRelayLine), writes);  // no more pulses: the relay drops
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  // A reset while the chain is still open does nothing.
  push(control::OperatorCommand::Kind::kReset);
  run(0.2);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  // Releasing alone does not restart, however long.
  press_estop(false);
  jog(0.5, 0.0, 5.0);
  run(2.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  EXPECT_FALSE(gpio_.output(kRelayLine));
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  // Reset with the chain closed: normal again, with a fresh enable edge at the truck.
  const std::uint64_t activations = truck_.status().activations;
  push(control::OperatorCommand::Kind::kReset);
  run(0.5);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  EXPECT_EQ(truck_.status().activations, activations + 1);
  EXPECT_EQ(truck_.status().mode, vehicle::Mode::kActive);
}

// The chain opens and closes again between two ticks (a loose wire): still an e-stop.
TEST_F(FaultInjection, EstopPulseShorterThanATickLatches) {
  start();
  drive(0.5);
  press_estop(true);
  press_estop(false);
  run(kTick);
  EXPECT_EQ(status().safety_reason, safety::Reason::kEstop);
  EXPECT_EQ(status().io.estop.pulses, 1U);
  EXPECT_DOUBLE_EQ(status().sent.drive.speed_mps, 0.0);
  run(1.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
}

TEST_F(FaultInjection, EstopBounceOnReleaseDoesNotCountAsReleased) {
  start();
  drive(0.5);
  press_estop(true);
  run(0.5);
  // Contact bounce while being released: closed 20 ms, open 10 ms, closed 20 ms ...
  for (int i = 0; i < 5; ++i) {
    press_estop(false);
    run(0.02);
    press_estop(true);
    run(0.01);
  }
  push(control::OperatorCommand::Kind::kReset);
  run(kTick);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  EXPECT_TRUE(status().io.estop.pressed);
}

TEST_F(FaultInjection, OperatorOverrideDisengagesAndLatches) {
  start();
  drive(1.0);
  truck_.gateway().set_operator_override(true);
  const double t0 = clock_.now();
  const double seen = run_until(
      [](const app::LoopStatus& s) { return s.safety_reason == safety::Reason::kOverride; }, 1.0);
  ASSERT_GT(seen, 0.0);
  // The system-state report (20 Hz) carries it: one report period plus the tick that reads it.
  EXPECT_LE(seen - t0, 0.05 + kTick + 1e-9);
  EXPECT_DOUBLE_EQ(status().sent.drive.speed_mps, 0.0);
  EXPECT_FALSE(status().relay_enable);
  truck_.gateway().set_operator_override(false);
  run(1.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  EXPECT_FALSE(status().enable_sent);
  EXPECT_EQ(status().safety_reason, safety::Reason::kOverride);
}

TEST_F(FaultInjection, TineLidarLostWhileApproachingStopsWithinThreeScanPeriods) {
  start();
  drive(0.4, control::JogMode::kApproach);
  lidars_.scanning = false;
  const double last_scan = status().lidars[app::kTineLidar].last_arrival_s;
  const double stop_at = run_until(
      [](const app::LoopStatus& s) { return s.safety_state != safety::State::kNormal; }, 1.0);
  ASSERT_GT(stop_at, 0.0);
  EXPECT_EQ(status().safety_reason, safety::Reason::kLidarLost);
  EXPECT_LE(stop_at - last_scan, 3 * kScanDt + kTick + 1e-9);
  EXPECT_GT(stop_at - last_scan, 3 * kScanDt - 1e-9);  // not before the timeout either
  run(1.0);
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
}

TEST_F(FaultInjection, TravelJogDoesNotNeedTheLidarButApproachDoes) {
  start();
  lidars_.scanning = false;
  run(1.0);
  jog(0.4, 0.0, 2.0);  // travel: no LIDAR needed on the bench
  run(1.5);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  EXPECT_GT(speed(), 0.3);
  jog(0.4, 0.0, 2.0, control::JogMode::kApproach);  // towards a pallet: refused at once
  run(kTick);
  EXPECT_EQ(status().safety_reason, safety::Reason::kLidarLost);
}

TEST_F(FaultInjection, ApproachAndInsertionSpeedsAreLimited) {
  start();
  run(1.0);
  jog(3.0, 0.0, 3.0, control::JogMode::kApproach);
  run(3.0);
  EXPECT_LE(max_sent_speed_, 0.5 + 1e-9);
  EXPECT_NEAR(speed(), 0.5, 0.02);
  max_sent_speed_ = 0.0;
  jog(3.0, 0.0, 5.0, control::JogMode::kInsertion);
  run(2.0);
  EXPECT_LE(speed(), 0.2 + 0.02);
  run(1.5);
  EXPECT_NEAR(speed(), 0.2, 0.02);
}

TEST_F(FaultInjection, MastSensorLostInhibitsTheMastAndLimitsDrivingToCrawl) {
  start(/*mast_sensor=*/true);
  run(1.0);
  ASSERT_TRUE(status().io.mast_sensor.has_reading);
  ASSERT_FALSE(status().mast_inhibited);
  ASSERT_TRUE(mast_server_->set_fault(sim::MastSensorFault::kSilent).ok());
  const double silent_at = clock_.now();
  const double inhibited = run_until(
      [](const app::LoopStatus& s) { return s.mast_inhibited && s.io.mast_sensor.timeouts > 0; },
      2.0);
  ASSERT_GT(inhibited, 0.0);
  // stale_s (0.5) after the last good reading, which is at most one poll period (50 ms) old.
  EXPECT_LE(inhibited - silent_at, 0.5 + 0.05 + kTick + 1e-9);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);  // not a stop
  // The mast does not move...
  const double height = truck_.state().mast_height_m;
  mast(0.3, 1.0);
  run(1.0);
  EXPECT_DOUBLE_EQ(status().sent.mast.lift_velocity_mps, 0.0);
  EXPECT_NEAR(truck_.state().mast_height_m, height, 1e-6);
  // ...and with the carriage low the truck may crawl, no faster.
  jog(1.5, 0.0, 4.0);
  run(4.0);
  EXPECT_LE(max_sent_speed_, 0.2 + 1e-9);
  EXPECT_NEAR(speed(), 0.2, 0.02);
  // The sensor answers again: limits lift.
  ASSERT_TRUE(mast_server_->set_fault(sim::MastSensorFault::kNone).ok());
  run(0.3);
  EXPECT_FALSE(status().mast_inhibited);
  jog(1.0, 0.0, 4.0);
  run(3.0);
  EXPECT_NEAR(speed(), 1.0, 0.03);
}

TEST_F(FaultInjection, MastSensorLostWithTheCarriageRaisedForbidsDriving) {
  start(/*mast_sensor=*/true);
  run(1.0);
  mast(0.3, 2.5);  // to about 0.8 m, above the 0.5 m travel height
  run(3.0);
  ASSERT_GT(truck_.state().mast_height_m, 0.6);
  ASSERT_TRUE(mast_server_->set_fault(sim::MastSensorFault::kException).ok());
  run(1.0);
  ASSERT_TRUE(status().mast_inhibited);
  EXPECT_GT(status().io.mast_sensor.exceptions, 0U);
  max_sent_speed_ = 0.0;
  jog(0.5, 0.0, 2.0);
  run(2.0);
  EXPECT_DOUBLE_EQ(max_sent_speed_, 0.0);
  EXPECT_DOUBLE_EQ(speed(), 0.0);
}

TEST_F(FaultInjection, BurstOfLoopOverrunsStops) {
  start();
  drive(1.0);
  run(4 * kTick, /*late=*/true);  // four late cycles in the window: tolerated
  run(kTick);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  run(kTick, /*late=*/true);  // the fifth
  EXPECT_EQ(status().safety_state, safety::State::kStopping);
  EXPECT_EQ(status().safety_reason, safety::Reason::kLoopOverruns);
  // A controlled stop: ramped at stop_decel (1.0 m/s^2), not cut.
  run(0.2);
  EXPECT_GT(speed(), 0.6);
  run(2.0);
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
}

TEST_F(FaultInjection, BusOffStopsRecoversAndNeedsReset) {
  start();
  drive(1.0);
  bus_.set_bus_off(*bus_.index_of("forkliftd"), true);
  run(kTick);
  EXPECT_EQ(status().safety_reason, safety::Reason::kBusOff);
  EXPECT_TRUE(status().health.bus_off);
  EXPECT_FALSE(status().relay_enable);
  // Nothing of ours reaches the truck now: its own 100 ms command timeout stops it.
  run(1.5);
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  EXPECT_NE(truck_.status().mode, vehicle::Mode::kActive);
  // The controller recovers (the kernel's restart-ms): frames flow, the link says so...
  bus_.set_bus_off(*bus_.index_of("forkliftd"), false);
  run(0.5);
  EXPECT_FALSE(status().health.bus_off);
  // ...but nothing moves until a reset.
  jog(0.5, 0.0, 2.0);
  run(1.0);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);
  EXPECT_DOUBLE_EQ(speed(), 0.0);
  push(control::OperatorCommand::Kind::kReset);
  run(0.5);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  jog(0.5, 0.0, 2.0);
  run(1.5);
  EXPECT_NEAR(speed(), 0.5, 0.03);
  EXPECT_EQ(status().bus_off_episodes, 1U);
}

// Error passive and TX timeouts are warnings: counted and logged, no stop while frames flow.
TEST_F(FaultInjection, ErrorPassiveAndTxTimeoutAreCountedNotStops) {
  start();
  drive(0.5);
  const std::size_t ep = *bus_.index_of("forkliftd");
  bus_.inject_error(ep, hal::CanErrorKind::kControllerProblem);
  bus_.inject_error(ep, hal::CanErrorKind::kControllerProblem);
  bus_.inject_error(ep, hal::CanErrorKind::kTxTimeout);
  bus_.inject_error(ep, hal::CanErrorKind::kBusOff);  // not injectable this way: ignored
  run(0.5);
  EXPECT_EQ(status().health.controller_problems, 2U);
  EXPECT_EQ(status().health.tx_timeouts, 1U);
  EXPECT_EQ(status().health.bus_errors, 3U);
  EXPECT_FALSE(status().health.bus_off);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  EXPECT_NEAR(speed(), 0.5, 0.03);
}

TEST_F(FaultInjection, FlappingBusIsHeldOffForAMinute) {
  start();
  run(1.0);
  const std::size_t ep = *bus_.index_of("forkliftd");
  for (int i = 0; i < 3; ++i) {
    bus_.set_bus_off(ep, true);
    run(0.2);
    bus_.set_bus_off(ep, false);
    run(2.0);
  }
  EXPECT_TRUE(status().bus_off_flapping);
  push(control::OperatorCommand::Kind::kReset);
  run(30.0);
  push(control::OperatorCommand::Kind::kReset);
  run(0.5);
  EXPECT_EQ(status().safety_state, safety::State::kLatched);  // still held
  EXPECT_EQ(status().safety_reason, safety::Reason::kBusOff);
  run(30.0);  // 60 s after the bus was last off
  EXPECT_FALSE(status().bus_off_held);
  push(control::OperatorCommand::Kind::kReset);
  run(0.5);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
}

TEST_F(FaultInjection, CommandsBeyondEveryLimitAreClampedNeverSent) {
  start();
  run(1.0);
  jog(4.0, 85.0, 4.0);  // beyond the travel speed and the steering range
  double max_steer = 0.0;
  double max_step = 0.0;
  double previous = 0.0;
  for (int i = 0; i < 400; ++i) {
    run(kTick);
    const vehicle::CommandSet& sent = status().sent;
    max_steer = std::max(max_steer, std::fabs(sent.steering.angle_rad));
    max_step = std::max(max_step, sent.drive.speed_mps - previous);
    previous = sent.drive.speed_mps;
  }
  EXPECT_LE(max_sent_speed_, 1.5 + 1e-9);
  EXPECT_NEAR(max_sent_speed_, 1.5, 1e-6);
  EXPECT_LE(max_steer, 70.0 * kDegToRad + 1e-6);
  EXPECT_LE(max_step, 0.8 * kTick + 1e-9);  // the acceleration limit, per tick
  EXPECT_GT(status().clamped, 0U);
  // The mast: faster than the lift limit, a tilt beyond the range.
  control::OperatorCommand c;
  c.kind = control::OperatorCommand::Kind::kStop;
  ASSERT_TRUE(loop_->push_command(c));
  run(3.0);
  c.kind = control::OperatorCommand::Kind::kMast;
  c.has_lift = true;
  c.lift_mps = 0.6;
  c.has_tilt = true;
  c.tilt_rad = -0.2;
  c.duration_s = 0.5;
  ASSERT_TRUE(loop_->push_command(c));
  double max_lift = 0.0;
  double min_tilt = 0.0;
  for (int i = 0; i < 50; ++i) {
    run(kTick);
    max_lift = std::max(max_lift, status().sent.mast.lift_velocity_mps);
    min_tilt = std::min(min_tilt, status().sent.mast.tilt_angle_rad);
  }
  EXPECT_NEAR(max_lift, 0.3, 1e-9);
  EXPECT_GE(min_tilt, -0.17 - 1e-9);
  // Only the command frames of the DBC ever left the daemon.
  for (std::uint32_t id : ids_seen_) {
    if (id < 0x200) {
      EXPECT_TRUE(safety::Supervisor::transmit_allowed(id)) << std::hex << id;
    }
  }
  EXPECT_EQ(ids_seen_.count(0x101), 1U);
}

// The loop's tick with every safety device attached (e-stop, relay, beacon, horn, mast sensor,
// LIDAR freshness) allocates nothing; the mast sensor's poll runs on another thread in the daemon
// and is left out of the count here.
TEST_F(FaultInjection, LoopStepWithEverySafetyDeviceDoesNotAllocate) {
  start(/*mast_sensor=*/true);
  run(1.0);
  jog(0.4, 5.0, 3.0, control::JogMode::kApproach);
  mast(0.1, 1.0);
  std::uint64_t counted = 0;
  for (int i = 0; i < 300; ++i) {
    ++tick_;
    clock_.set(static_cast<double>(tick_) * 0.005);
    truck_.step(clock_.now());
    if (tick_ % 10 == 0) poller_->poll_once();
    if (tick_ % 2 == 0) {
      const std::uint64_t before = core::alloc_counter::thread_count();
      {
        core::alloc_counter::ScopedCounting counting;
        loop_->step(clock_.now(), static_cast<std::uint64_t>(tick_ / 2));
      }
      counted += core::alloc_counter::thread_count() - before;
    }
    drain();
  }
  EXPECT_EQ(counted, 0U);
  EXPECT_GT(truck_.state().odometer_m, 0.1);
  EXPECT_EQ(status().safety_state, safety::State::kNormal);
  EXPECT_TRUE(status().io.mast_sensor.has_reading);
}

}  // namespace
}  // namespace forklift
