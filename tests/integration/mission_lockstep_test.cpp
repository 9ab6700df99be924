// Whole missions through the daemon's control loop in lock-step on a virtual clock, assembled as
// app::run_trial assembles a campaign trial: the simulated truck (its drive-by-wire gateway on the
// fake CAN bus), the PalletWorld the tines act on, the three simulated LIDARs through the
// perception stage, the inline planner and the loop built from the default configuration. The
// scenarios are written here (no randomisation, no extrinsic error, an ideal truck) so each run is
// deterministic; every time bound is on virtual time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "app/config.hpp"
#include "app/control_loop.hpp"
#include "app/loop_params.hpp"
#include "app/planner_worker.hpp"
#include "app/sim_lidar_feed.hpp"
#include "core/alloc_counter.hpp"
#include "core/event_log.hpp"
#include "geometry/pose2.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "sim/pallet_world.hpp"
#include "sim/scenario.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift {
namespace {

constexpr double kStepS = 0.005;  // the truck and the world: 200 Hz
constexpr double kTickS = 0.01;   // the loop: 100 Hz
constexpr double kEngageS = 1.0;  // the supervisor's start-up and the enable edge
constexpr double kScanS = 0.025;  // the LIDARs: 40 Hz
using geometry::kDegToRad;
constexpr double kEps = 1e-9;

// An empty EPAL on the ground, its long face 5 m straight ahead; exact sensors on their nominal
// mounts (range noise only), an ideal truck (no slip, lag or gyro error).
sim::Scenario ground_epal() {
  sim::Scenario s;
  s.path = "mission_lockstep:ground_epal";
  sim::PalletSpec p;
  p.type = sim::PalletType::kEpal;
  p.x_m = 5.0;
  p.on = sim::Support::kGround;
  s.pallet = p;
  s.mission.action = sim::MissionAction::kPickup;
  s.mission.voi = {5.0, 0.0, 1.0};
  s.noise.seed = 1;
  s.dynamics.gyro_bias_radps = 0.0;
  s.dynamics.gyro_noise_radps = 0.0;
  return s;
}

// The same pallet 0.1 m in from the edge of a 1.2 m high truck bed whose edge is 6 m ahead.
sim::Scenario truck_epal() {
  sim::Scenario s = ground_epal();
  s.path = "mission_lockstep:truck_epal";
  sim::TruckSpec t;
  t.bed_height_m = 1.2;
  t.x_m = 6.0;
  s.truck = t;
  s.pallet->x_m = 6.1;
  s.pallet->on = sim::Support::kTruck;
  s.mission.voi = {6.1, 0.0, 1.0};
  return s;
}

// run_trial's truck_config, for these scenarios.
sim::SimTruckConfig truck_config(const sim::Scenario& s) {
  sim::SimTruckConfig c;
  c.seed = 1;
  const sim::DynamicsSpec& d = s.dynamics;
  c.model.slip_ratio = d.slip_ratio;
  c.model.slip_sigma = d.slip_sigma;
  c.model.side_slip_rad = d.side_slip_rad;
  c.model.steering_time_constant_s = d.steering_lag_s;
  c.model.steering_dead_band_rad = d.steering_dead_band_rad;
  c.model.yaw_rate_bias_radps = d.gyro_bias_radps;
  c.model.yaw_rate_noise_sigma_radps = d.gyro_noise_radps;
  c.model.encoder_counts_per_m = d.encoder_counts_per_m;
  c.start_x_m = s.start.x_m;
  c.start_y_m = s.start.y_m;
  c.start_yaw_rad = s.start.yaw_rad;
  return c;
}

// The loop as run_trial builds it: the default configuration, the truck's start pose, the mounts
// the daemon believes (the scenario's nominal ones).
app::ControlLoopParams trial_params(const sim::Scenario& s) {
  app::ControlLoopParams p = app::loop_params(app::Config{});
  p.initial_pose = {s.start.x_m, s.start.y_m, s.start.yaw_rad};
  p.mounts = {s.mounts.tine, s.mounts.left, s.mounts.right};
  return p;
}

perception::ScanProcessorConfig processor_config(const app::ControlLoopParams& p) {
  perception::ScanProcessorConfig c;
  c.mounts = p.mounts;
  return c;
}

mission::Directive pickup_of(const sim::Scenario& s) {
  mission::Directive d;
  d.action = mission::Action::kPickup;
  d.support = s.pallet && s.pallet->on == sim::Support::kTruck ? mission::Support::kTruck
                                                               : mission::Support::kGround;
  d.voi = {s.mission.voi[0], s.mission.voi[1]};
  d.voi_radius_m = s.mission.voi[2];
  return d;
}

bool ended(mission::State s) {
  return s == mission::State::kDone || s == mission::State::kFailed ||
         s == mission::State::kAborted;
}

// One lock-step run: everything run_trial wires together, stepped the way it steps them.
class Trial {
 public:
  explicit Trial(const sim::Scenario& scenario)
      : scenario_(scenario),
        params_(trial_params(scenario_)),
        bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 2, .seed = 1}),
        daemon_ep_(bus_.connect("forkliftd")),
        truck_ep_(bus_.connect("truck")),
        truck_(*truck_ep_, truck_config(scenario_)),
        world_(scenario_),
        link_(*daemon_ep_),
        lidars_(world_, scenario_, truck_.state(), processor_config(params_)),
        loop_(link_, params_, log_, &lidars_, {}, &planner_) {}

  // One 5 ms step of the truck and the world; the loop on every second one. With `counting`, the
  // loop's step is counted for heap allocations, and the ticks that handed a request to the
  // planner are counted apart: InlinePlanner plans (OMPL allocates) inside submit(), on the loop
  // thread here, where the daemon's PlannerWorker plans on its own thread.
  void step(bool counting = false) {
    const double t = static_cast<double>(steps_ + 1) * kStepS;
    clock_.set(t);
    truck_.step(t);
    world_.step(truck_.state(), t);
    if (steps_ % 2 == 1) {
      const std::uint32_t plans = loop_.read_status().mission.plans;
      const std::uint64_t before = core::alloc_counter::thread_count();
      if (counting) {
        core::alloc_counter::ScopedCounting on;
        loop_.step(t, static_cast<std::uint64_t>(steps_ / 2));
      } else {
        loop_.step(t, static_cast<std::uint64_t>(steps_ / 2));
      }
      last_tick_s_ = t;
      if (counting) {
        const std::uint64_t n = core::alloc_counter::thread_count() - before;
        if (status().mission.plans != plans) {
          ++planning_ticks_;
          planning_allocations_ += n;
        } else {
          ++counted_ticks_;
          allocations_ += n;
        }
      }
    }
    ++steps_;
    core::LogEvent ev;
    while (log_.pop(ev)) {
    }
  }

  // Up to the next loop tick (inclusive).
  void tick(bool counting = false) {
    const double before = last_tick_s_;
    while (last_tick_s_ == before) step(counting);
  }

  void run(double seconds, bool counting = false) {
    const long n = std::lround(seconds / kStepS);
    for (long i = 0; i < n; ++i) step(counting);
  }

  // Engaged (the supervisor normal), then the directive pushed as run_trial pushes it.
  void start(const mission::Directive& d) {
    run(kEngageS);
    ASSERT_EQ(status().safety_state, safety::State::kNormal);
    ASSERT_TRUE(loop_.push_mission({app::MissionCommand::Kind::kStart, d}));
    tick();
    ASSERT_EQ(status().mission.missions, 1U);
  }

  // Loop ticks until `done(status)` holds after one; false after `limit_s` of virtual time or a
  // contact of the forklift with the pallet or the truck.
  template <class Done>
  bool run_until(Done done, double limit_s, bool counting = false) {
    const double until = last_tick_s_ + limit_s;
    while (last_tick_s_ < until) {
      tick(counting);
      if (contact()) return false;
      if (done(status())) return true;
    }
    return false;
  }

  bool run_to(mission::State state, double limit_s = 120.0) {
    return run_until([state](const app::LoopStatus& s) { return s.mission.state == state; },
                     limit_s);
  }

  [[nodiscard]] bool contact() const {
    return world_.first_contact().has_value() || world_.first_truck_contact().has_value();
  }
  // What the trial would report as the contact ("" without one).
  [[nodiscard]] std::string contact_text() const {
    if (world_.first_contact()) {
      return std::string("pallet contact: ") + world_.first_contact()->what + " on " +
             world_.first_contact()->part;
    }
    if (world_.first_truck_contact()) {
      return std::string("truck contact: ") + world_.first_truck_contact()->what + " on " +
             world_.first_truck_contact()->part;
    }
    return "";
  }

  const app::LoopStatus& status() { return loop_.read_status(); }
  [[nodiscard]] const sim::ForkliftState& truck() const { return truck_.state(); }
  [[nodiscard]] const sim::PalletWorld& world() const { return world_; }
  [[nodiscard]] double last_tick_s() const { return last_tick_s_; }
  app::ControlLoop& loop() { return loop_; }
  app::SimLidarFeed& lidars() { return lidars_; }
  [[nodiscard]] const app::ControlLoopParams& params() const { return params_; }

  [[nodiscard]] std::uint64_t allocations() const { return allocations_; }
  [[nodiscard]] std::uint64_t counted_ticks() const { return counted_ticks_; }
  [[nodiscard]] std::uint64_t planning_ticks() const { return planning_ticks_; }
  [[nodiscard]] std::uint64_t planning_allocations() const { return planning_allocations_; }

 private:
  sim::Scenario scenario_;
  app::ControlLoopParams params_;
  hal::VirtualClock clock_;
  hal::FakeCanBus bus_;
  std::unique_ptr<hal::CanBus> daemon_ep_;
  std::unique_ptr<hal::CanBus> truck_ep_;
  sim::SimTruck truck_;
  sim::PalletWorld world_;
  vehicle::VehicleLink link_;
  app::SimLidarFeed lidars_;
  app::InlinePlanner planner_;
  core::EventLog log_;
  app::ControlLoop loop_;
  long steps_ = 0;
  double last_tick_s_ = 0.0;
  std::uint64_t allocations_ = 0;
  std::uint64_t counted_ticks_ = 0;
  std::uint64_t planning_ticks_ = 0;
  std::uint64_t planning_allocations_ = 0;
};

// Driving along the approach's law, well before the pallet.
bool approaching(const app::LoopStatus& s) {
  return s.mission.state == mission::State::kApproach && s.mission.phase == mission::Phase::kLaw &&
         s.feedback.wheel.speed_mps > 0.25 && s.mission.tips_to_face_m > 2.0;
}

TEST(MissionLockStep, GroundPickupSucceedsWithoutAllocatingOnTheLoop) {
  const sim::Scenario scenario = ground_epal();
  Trial trial(scenario);
  trial.start(pickup_of(scenario));
  ASSERT_TRUE(trial.run_until([](const app::LoopStatus& s) { return ended(s.mission.state); },
                              120.0, /*counting=*/true))
      << trial.contact_text() << " state " << mission::to_string(trial.status().mission.state);
  const mission::MissionStatus m = trial.status().mission;
  ASSERT_EQ(m.state, mission::State::kDone)
      << m.failure << " in " << mission::to_string(m.failed_in);
  trial.run(0.5);  // the truck comes to a stop; what the world sees then still counts
  EXPECT_FALSE(trial.contact()) << trial.contact_text();
  EXPECT_TRUE(trial.world().lifted());
  EXPECT_EQ(trial.world().state(), sim::PalletState::kCarried);
  EXPECT_TRUE(trial.status().mission.carrying);
  EXPECT_DOUBLE_EQ(trial.truck().speed_mps, 0.0);
  EXPECT_EQ(trial.status().safety_state, safety::State::kNormal);
  // The campaign's measurement: where the tine tips crossed the face.
  ASSERT_TRUE(trial.world().crossing().has_value());
  EXPECT_LT(std::abs(trial.world().crossing()->lateral_m), 0.02);
  EXPECT_LT(std::abs(trial.world().crossing()->heading_rad), 1.0 * kDegToRad);
  // The loop allocated nothing on any tick of the mission but those that handed the planner its
  // request (InlinePlanner plans inside submit(); the daemon's PlannerWorker does not).
  EXPECT_GT(trial.counted_ticks(), 1000U);
  EXPECT_EQ(trial.allocations(), 0U);
  EXPECT_EQ(trial.planning_ticks(), 1U);  // one plan: the approach
  ::testing::Test::RecordProperty("crossing_lateral_m",
                                  std::to_string(trial.world().crossing()->lateral_m));
  ::testing::Test::RecordProperty(
      "crossing_heading_deg", std::to_string(trial.world().crossing()->heading_rad / kDegToRad));
  ::testing::Test::RecordProperty("counted_ticks", std::to_string(trial.counted_ticks()));
  ::testing::Test::RecordProperty("planning_ticks", std::to_string(trial.planning_ticks()));
  ::testing::Test::RecordProperty("planning_allocations",
                                  std::to_string(trial.planning_allocations()));
  ::testing::Test::RecordProperty("done_at_s", std::to_string(m.state_since_s));
}

TEST(MissionLockStep, StalledMissionIsStoppedByTheSupervisorOnItsHeartbeat) {
  const sim::Scenario scenario = ground_epal();
  Trial trial(scenario);
  trial.start(pickup_of(scenario));
  ASSERT_TRUE(trial.run_until(approaching, 60.0)) << trial.contact_text();
  ASSERT_EQ(trial.status().safety_state, safety::State::kNormal);
  const double last_heartbeat = trial.last_tick_s();  // the last tick that stepped the mission
  trial.loop().stall_mission(true);
  const double timeout = trial.params().safety_timeouts.command_source_s;
  ASSERT_DOUBLE_EQ(timeout, 0.2);
  ASSERT_TRUE(trial.run_until(
      [](const app::LoopStatus& s) { return s.safety_state != safety::State::kNormal; }, 1.0))
      << trial.contact_text();
  const double stop_at = trial.last_tick_s();
  EXPECT_EQ(trial.status().safety_state, safety::State::kStopping);
  EXPECT_EQ(trial.status().safety_reason, safety::Reason::kCommandSourceLost);
  EXPECT_LE(stop_at - last_heartbeat, timeout + kTickS + kEps);
  EXPECT_GT(stop_at - last_heartbeat, timeout - kEps);  // not before the timeout either
  // The held setpoint still asks for motion; the supervisor ramps the truck to a stop regardless.
  EXPECT_TRUE(trial.status().setpoint.motion);
  trial.run(3.0);
  EXPECT_DOUBLE_EQ(trial.truck().speed_mps, 0.0);
  EXPECT_EQ(trial.status().safety_state, safety::State::kLatched);
  EXPECT_EQ(trial.status().safety_reason, safety::Reason::kCommandSourceLost);
  EXPECT_EQ(trial.status().mission.state, mission::State::kApproach);  // never stepped again
  EXPECT_FALSE(trial.contact()) << trial.contact_text();
  // Unstalled, the mission finds the supervisor stopped and fails for it.
  trial.loop().stall_mission(false);
  trial.tick();
  EXPECT_EQ(trial.status().mission.state, mission::State::kFailed);
  EXPECT_EQ(std::string(trial.status().mission.failure), "safety stop");
  EXPECT_FALSE(trial.status().mission_active);
}

TEST(MissionLockStep, TineLidarQuietDuringInsertionStopsWithinThreeScanPeriods) {
  const sim::Scenario scenario = ground_epal();
  Trial trial(scenario);
  trial.start(pickup_of(scenario));
  ASSERT_TRUE(trial.run_to(mission::State::kInsert))
      << trial.contact_text() << " " << trial.status().mission.failure;
  trial.lidars().set_silent(perception::kTineSlot, true);
  // Scans captured before the silence are still in flight (20 ms latency): the bound counts
  // from the last one that reached the loop.
  double last_scan = trial.status().lidars[app::kTineLidar].last_arrival_s;
  ASSERT_TRUE(trial.run_until(
      [&](const app::LoopStatus& s) {
        if (s.safety_state == safety::State::kNormal) {
          last_scan = s.lidars[app::kTineLidar].last_arrival_s;
        }
        return s.safety_state != safety::State::kNormal;
      },
      1.0))
      << trial.contact_text();
  const double stop_at = trial.last_tick_s();
  EXPECT_EQ(trial.status().safety_reason, safety::Reason::kLidarLost);
  EXPECT_EQ(trial.status().lidars[app::kTineLidar].last_arrival_s, last_scan);
  EXPECT_LE(stop_at - last_scan, 3 * kScanS + kTickS + kEps);
  EXPECT_GT(stop_at - last_scan, 3 * kScanS - kEps);
  trial.tick();  // the mission sees the supervisor stopping at its next step
  const mission::MissionStatus m = trial.status().mission;
  EXPECT_EQ(m.state, mission::State::kFailed);
  EXPECT_EQ(m.failed_in, mission::State::kInsert);
  EXPECT_EQ(std::string(m.failure), "safety stop");
  trial.run(2.0);
  EXPECT_DOUBLE_EQ(trial.truck().speed_mps, 0.0);
  EXPECT_EQ(trial.status().safety_state, safety::State::kLatched);
  EXPECT_FALSE(trial.contact()) << trial.contact_text();
  EXPECT_FALSE(trial.world().lifted());
}

TEST(MissionLockStep, AbortDuringTheApproachStandsWithinTheStoppingDistance) {
  const sim::Scenario scenario = ground_epal();
  Trial trial(scenario);
  trial.start(pickup_of(scenario));
  ASSERT_TRUE(trial.run_until(approaching, 60.0)) << trial.contact_text();
  ASSERT_TRUE(trial.loop().push_mission({app::MissionCommand::Kind::kAbort, {}}));
  const double v0 = trial.truck().speed_mps;
  const double commanded0 = trial.status().sent.drive.speed_mps;
  const double odometer0 = trial.truck().odometer_m;
  const double mast0 = trial.truck().mast_height_m;
  trial.tick();  // the abort is taken
  const mission::MissionStatus m = trial.status().mission;
  EXPECT_EQ(m.state, mission::State::kAborted);
  EXPECT_EQ(m.failed_in, mission::State::kApproach);
  EXPECT_EQ(std::string(m.failure), "aborted by the operator");
  EXPECT_FALSE(trial.status().mission_active);
  EXPECT_FALSE(trial.status().setpoint.motion);
  double max_lift = 0.0;
  for (int i = 0; i < 300; ++i) {
    trial.tick();
    max_lift = std::max(max_lift, std::abs(trial.status().sent.mast.lift_velocity_mps));
  }
  EXPECT_DOUBLE_EQ(trial.truck().speed_mps, 0.0);
  EXPECT_EQ(trial.status().safety_state, safety::State::kNormal);  // an abort is no fault
  // Standing is a request like any other: the supervisor ramps its command (not the measured
  // speed) down at 1.2 m/s^2, the drive follows with its 0.4 s lag, then the brake holds. The
  // truck, still accelerating towards the command when the abort came, must stand inside the
  // protective field the design gives the approach (docs/safety.md: 0.17 m).
  constexpr double kApproachFieldM = 0.17;
  const double stopped_in = trial.truck().odometer_m - odometer0;
  EXPECT_LE(stopped_in, kApproachFieldM);
  ::testing::Test::RecordProperty("abort_speed_mps", std::to_string(v0));
  ::testing::Test::RecordProperty("abort_commanded_mps", std::to_string(commanded0));
  ::testing::Test::RecordProperty("stopped_in_m", std::to_string(stopped_in));
  // The mast kept still.
  EXPECT_DOUBLE_EQ(max_lift, 0.0);
  EXPECT_NEAR(trial.truck().mast_height_m, mast0, 1e-3);
  EXPECT_FALSE(trial.contact()) << trial.contact_text();
}

TEST(MissionLockStep, PickupFromATruckBed) {
  const sim::Scenario scenario = truck_epal();
  Trial trial(scenario);
  trial.start(pickup_of(scenario));
  ASSERT_TRUE(
      trial.run_until([](const app::LoopStatus& s) { return ended(s.mission.state); }, 120.0))
      << trial.contact_text() << " state " << mission::to_string(trial.status().mission.state);
  const mission::MissionStatus m = trial.status().mission;
  ASSERT_EQ(m.state, mission::State::kDone)
      << m.failure << " in " << mission::to_string(m.failed_in);
  trial.run(0.5);
  EXPECT_FALSE(trial.contact()) << trial.contact_text();
  EXPECT_FALSE(trial.world().first_truck_contact().has_value());
  EXPECT_TRUE(trial.world().lifted());
  EXPECT_EQ(trial.world().state(), sim::PalletState::kCarried);
  EXPECT_TRUE(m.bed_estimate);
  EXPECT_NEAR(m.bed_height_m, 1.2, 0.02);
  ::testing::Test::RecordProperty("done_at_s", std::to_string(m.state_since_s));
}

}  // namespace
}  // namespace forklift
