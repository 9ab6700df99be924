// The engagement state machine alone, on virtual time at 100 Hz: scripted MissionInputs built
// from a sim::ForkliftModel (ideal sensors: the model's pose is the odometry), single-scan
// detections of a known pallet made by hand at 40 Hz while the scan plane is in its slot band and
// the mission asks for it, and plans from control::plan_approach on the request (delivered at the
// next tick, as the inline planner does). Each state's timeout and named failure, abort and the
// safety stop from every running state, the heartbeat, the perception request and tines_fit's
// known answers.
#include "mission/mission.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "control/approach_planner.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::mission {
namespace {

constexpr double kDt = 0.01;            // the loop's period
constexpr double kScanPeriodS = 0.025;  // the tine LIDAR at 40 Hz
constexpr double kStillMps = 0.005;     // the loop's standstill test: this slow for 0.2 s
constexpr double kStillForS = 0.2;
constexpr double kEps = 1e-9;

// EPAL entered on its long face, as the detector reports it: 382.5 mm openings centred
// +-263.75 mm from the face centre (sim/scene.cpp's geometry).
perception::PalletDetection epal_long_face() {
  perception::PalletDetection d;
  d.detected = true;
  d.width_m = 1.2;
  d.left = {0.26375, 0.3825};
  d.right = {-0.26375, 0.3825};
  d.classification.accepted = true;
  d.classification.type = "epal-long";
  return d;
}

// The same pallet's short face: 227.5 mm openings centred +-186.25 mm.
perception::PalletDetection epal_short_face() {
  perception::PalletDetection d = epal_long_face();
  d.width_m = 0.8;
  d.left = {0.18625, 0.2275};
  d.right = {-0.18625, 0.2275};
  d.classification.type = "epal-short";
  return d;
}

// GMA 48 x 40 in on its 40 in face: three 1-3/8 in stringers, openings 455.6 mm centred
// +-245.3 mm.
perception::PalletDetection gma_face() {
  constexpr double kInch = 0.0254;
  const double half = 20 * kInch - 1.375 * kInch;  // a slot from the centre stringer's side
  const double inner = 0.6875 * kInch;
  perception::PalletDetection d = epal_long_face();
  d.width_m = 40 * kInch;
  d.left = {0.5 * (inner + half), half - inner};
  d.right = {-0.5 * (inner + half), half - inner};
  d.classification.type = "gma";
  return d;
}

Directive ground_pickup() {
  Directive d;
  d.action = Action::kPickup;
  d.support = Support::kGround;
  d.voi = {5.0, 0.0};
  d.voi_radius_m = 1.0;
  return d;
}

Directive truck_pickup() {
  Directive d = ground_pickup();
  d.support = Support::kTruck;
  return d;
}

Directive ground_place() {
  Directive d;
  d.action = Action::kPlace;
  d.support = Support::kGround;
  d.voi = {4.0, 0.0};
  d.voi_radius_m = 1.0;
  return d;
}

sim::ForkliftModelParams ideal_truck() {
  sim::ForkliftModelParams p;
  p.yaw_rate_bias_radps = 0.0;
  p.yaw_rate_noise_sigma_radps = 0.0;
  return p;
}

// The mission, the truck it drives and the pallet its tine LIDAR sees, stepped together.
class Rig {
 public:
  explicit Rig(const MissionConfig& config = {}) : mission_(config), truck_(ideal_truck(), 1) {}

  // One loop tick: the inputs from the truck and the scripted sensors, the mission's step, its
  // setpoint applied to the truck for one period.
  const MissionOutputs& step() {
    const double now = now_s();
    const sim::ForkliftState& s = truck_.state();
    MissionInputs in;
    in.now_s = now;
    in.vehicle = {s.x_m, s.y_m, s.yaw_rad};
    in.speed_mps = s.speed_mps;
    in.steer_rad = s.steering_angle_rad;
    if (std::abs(s.speed_mps) > kStillMps) still_since_s_ = now;
    in.standing = now - still_since_s_ >= kStillForS;
    in.mast = {s.mast_height_m, s.tilt_rad};
    in.safety_normal = safety_normal;
    in.load_kg = load_kg;
    std::size_t n = 0;
    if (now >= next_scan_s_ - kEps) {
      next_scan_s_ += kScanPeriodS;
      if (observe(in, observation_)) n = 1;
    }
    in.pallets = {&observation_, n};
    in.beds = {beds.data(), beds.size()};
    in.plan = plan_ready_ ? &plan_ : nullptr;
    plan_ready_ = false;

    out_ = mission_.step(in);
    ++tick_;
    if (out_.plan_requested) {
      ++plan_requests_;
      last_request_ = out_.plan_request;
      if (deliver_plans) {
        control::plan_approach(out_.plan_request, plan_);
        plan_ready_ = true;
      }
    }
    sim::ActuatorInputs a;
    a.enabled = true;
    const bool drive = out_.setpoint.motion && !drive_jammed;
    a.speed_mps = drive ? out_.setpoint.speed_mps : 0.0;
    a.brake = drive ? 0.0 : 1.0;
    a.steering_angle_rad = out_.setpoint.steer_rad;
    a.lift_velocity_mps = mast_jammed ? 0.0 : out_.setpoint.lift_mps;
    a.tilt_rad = out_.setpoint.tilt_rad;
    truck_.step(kDt, a);
    return out_;
  }

  void run(double seconds) {
    const long ticks = std::lround(seconds / kDt);
    for (long i = 0; i < ticks; ++i) step();
  }

  // Steps until `done(*this)` holds after a tick; false after `limit_s` of virtual time.
  template <class Done>
  bool run_until(Done done, double limit_s) {
    const long ticks = std::lround(limit_s / kDt);
    for (long i = 0; i < ticks; ++i) {
      step();
      if (done(*this)) return true;
    }
    return false;
  }

  bool run_to(State state, double limit_s = 120.0) {
    return run_until([state](const Rig& r) { return r.state() == state; }, limit_s);
  }
  bool run_to_end(double limit_s = 120.0) {
    return run_until([](const Rig& r) { return !r.mission().running(); }, limit_s);
  }

  // The time of the last step (the one whose outputs out() holds).
  [[nodiscard]] double last_s() const { return static_cast<double>(tick_ - 1) * kDt; }
  [[nodiscard]] double now_s() const { return static_cast<double>(tick_) * kDt; }
  [[nodiscard]] State state() const { return mission_.status().state; }
  [[nodiscard]] const MissionStatus& status() const { return mission_.status(); }
  [[nodiscard]] const MissionOutputs& out() const { return out_; }
  [[nodiscard]] Mission& mission() { return mission_; }
  [[nodiscard]] const Mission& mission() const { return mission_; }
  [[nodiscard]] const sim::ForkliftState& truck() const { return truck_.state(); }
  [[nodiscard]] int plan_requests() const { return plan_requests_; }
  [[nodiscard]] const control::ApproachPlan& plan() const { return plan_; }
  [[nodiscard]] const control::ApproachRequest& last_request() const { return last_request_; }

  // The scripted world and faults.
  std::optional<geometry::Pose2> pallet = geometry::Pose2{5.0, 0.0, 0.0};  // face centre, site
  perception::PalletDetection face = epal_long_face();
  double slot_low_m = 0.022;  // where the scan plane sees the slots (above the support)
  double slot_high_m = 0.100;
  // A pitched tine LIDAR: nearer than band_rise_within_m (sensor to face), the carriage heights
  // at which the plane is in the slots are band_rise_m higher.
  double band_rise_m = 0.0;
  double band_rise_within_m = 0.0;
  bool deliver_plans = true;
  bool drive_jammed = false;  // the truck does not move whatever it is told
  bool mast_jammed = false;   // neither does the mast
  bool safety_normal = true;
  double load_kg = -1.0;
  std::vector<estimation::BedMeasurement> beds;

 private:
  // The tine LIDAR's single-scan detection of the pallet, placed in the site frame, when the
  // mission asked for one (its last request), the face is inside the asked VOI and the scan plane
  // (25 mm below the tine top) is in the slot band.
  bool observe(const MissionInputs& in, PalletObservation& o) const {
    const perception::PerceptionRequest& p = out_.perception;
    if (!pallet || !p.pallet) return false;
    const double plane = in.mast.height_m - mission_.config().scan_plane_below_tine_top_m;
    const geometry::Point2 sensor = geometry::transform(in.vehicle, {1.10, 0.264});
    const double range = std::hypot(pallet->x_m - sensor.x_m, pallet->y_m - sensor.y_m);
    const double rise = range < band_rise_within_m ? band_rise_m : 0.0;
    if (plane < slot_low_m + rise || plane > slot_high_m + rise) return false;
    if (std::hypot(pallet->x_m - p.voi_site.x_m, pallet->y_m - p.voi_site.y_m) > p.voi_radius_m) {
      return false;
    }
    o.capture_s = in.now_s;
    o.z_m = plane;
    o.range_m = range;
    o.site = face;
    o.site.x_m = pallet->x_m;
    o.site.y_m = pallet->y_m;
    o.site.yaw_rad = pallet->yaw_rad;
    return true;
  }

  Mission mission_;
  sim::ForkliftModel truck_;
  MissionOutputs out_{};
  PalletObservation observation_{};
  control::ApproachPlan plan_{};
  control::ApproachRequest last_request_{};
  bool plan_ready_ = false;
  int plan_requests_ = 0;
  long tick_ = 0;
  double still_since_s_ = 0.0;
  double next_scan_s_ = 0.0;
};

// A failed, aborted or finished mission: the truck commanded to stand, the tines still, and no
// heartbeat any more.
void expect_stands_with_tines_still(const MissionOutputs& out) {
  EXPECT_FALSE(out.setpoint.motion);
  EXPECT_DOUBLE_EQ(out.setpoint.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(out.setpoint.lift_mps, 0.0);
  EXPECT_FALSE(out.active);
  EXPECT_DOUBLE_EQ(out.heartbeat_s, -1.0);
  EXPECT_FALSE(out.plan_requested);
}

// After the end the truck comes to a standstill and the mast does not move.
void expect_settles(Rig& rig) {
  const double mast = rig.truck().mast_height_m;
  rig.run(2.0);
  expect_stands_with_tines_still(rig.out());
  EXPECT_DOUBLE_EQ(rig.truck().speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(rig.truck().mast_height_m, mast);
}

// Runs `rig` into `state`, then on until it fails; checks the state's timeout (counted from the
// state's entry, the failure on the first tick past it) and its named reason.
void expect_times_out(Rig& rig, State state, double timeout_s, const std::string& reason) {
  ASSERT_TRUE(rig.run_to(state)) << "never reached " << to_string(state) << "; ended "
                                 << to_string(rig.state()) << ": " << rig.status().failure;
  const double entered = rig.status().state_since_s;
  ASSERT_TRUE(rig.run_to_end(timeout_s + 1.0)) << "still " << to_string(rig.state());
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, state);
  EXPECT_EQ(std::string(rig.status().failure), reason);
  const double failed_at = rig.status().state_since_s;
  EXPECT_DOUBLE_EQ(failed_at, rig.last_s());  // on the tick it noticed
  EXPECT_GT(failed_at - entered, timeout_s - kEps);
  EXPECT_LE(failed_at - entered, timeout_s + kDt + kEps);
  expect_stands_with_tines_still(rig.out());
  expect_settles(rig);
}

TEST(Mission, ADirectiveIsRefusedWhileOneRuns) {
  Rig rig;
  EXPECT_FALSE(rig.mission().running());
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  EXPECT_FALSE(rig.mission().start(truck_pickup(), rig.now_s()));  // one is pending already
  rig.step();
  EXPECT_EQ(rig.state(), State::kScan);
  EXPECT_EQ(rig.status().missions, 1U);
  EXPECT_FALSE(rig.mission().start(truck_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kApproach));
  EXPECT_FALSE(rig.mission().start(ground_place(), rig.now_s()));
  rig.step();
  EXPECT_EQ(rig.status().directive.support, Support::kGround);  // the refused ones changed nothing
  EXPECT_EQ(rig.status().missions, 1U);
  rig.mission().abort(rig.now_s());
  rig.step();
  EXPECT_EQ(rig.state(), State::kAborted);
  EXPECT_TRUE(rig.mission().start(truck_pickup(), rig.now_s()));
  rig.step();
  EXPECT_EQ(rig.state(), State::kScan);
  EXPECT_EQ(rig.status().directive.support, Support::kTruck);
  EXPECT_EQ(rig.status().missions, 2U);
}

// The reference run: a ground pickup end to end, with the heartbeat on every running tick.
TEST(Mission, GroundPickupRunsEveryStateWithAHeartbeatWhileRunning) {
  Rig rig;
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  std::vector<State> seen;
  bool heartbeat_ok = true;
  const bool ended = rig.run_until(
      [&](const Rig& r) {
        if (seen.empty() || seen.back() != r.state()) seen.push_back(r.state());
        if (r.mission().running()) {
          heartbeat_ok = heartbeat_ok && r.out().active && r.out().heartbeat_s == r.last_s();
        }
        return !r.mission().running();
      },
      120.0);
  ASSERT_TRUE(ended);
  EXPECT_TRUE(heartbeat_ok);
  ASSERT_EQ(rig.state(), State::kDone)
      << rig.status().failure << " in " << to_string(rig.status().failed_in);
  const std::vector<State> expected{State::kScan, State::kApproach, State::kAlign, State::kInsert,
                                    State::kLift, State::kBackOut,  State::kLower, State::kDone};
  EXPECT_EQ(seen, expected);
  EXPECT_TRUE(rig.status().carrying);
  EXPECT_EQ(std::string(rig.status().pallet_type), "epal-long");
  EXPECT_EQ(rig.plan_requests(), 1);
  EXPECT_EQ(rig.plan().kind, control::ApproachKind::kDirect);
  EXPECT_EQ(rig.status().align_attempts, 0);
  // The estimate is the pallet (exact detections), the tines at the slot band's middle.
  EXPECT_NEAR(rig.status().pallet.x_m, 5.0, 1e-3);
  EXPECT_NEAR(rig.status().pallet.y_m, 0.0, 1e-3);
  EXPECT_NEAR(rig.status().pallet.yaw_rad, 0.0, 1e-3);
  // Carrying at the travel height: the deck's underside (0.122 m) at 0.15 m.
  EXPECT_NEAR(rig.truck().mast_height_m, 0.15 + 0.122, 0.005);
  EXPECT_DOUBLE_EQ(rig.out().heartbeat_s, -1.0);
  EXPECT_FALSE(rig.out().active);
  expect_stands_with_tines_still(rig.out());
  expect_settles(rig);
}

// Not aligned at the pre-insertion pose: not straight back (that keeps the heading error), but a
// manoeuvre planned without the direct option back onto the line, retreat_m behind the
// pre-insertion pose, then the law again; after align_retries such tries, a named failure.
TEST(Mission, AFailedAlignmentManoeuvresBackOntoTheLineAndTriesAgain) {
  MissionConfig c;
  c.align_lateral_m = -1.0;  // never met: every check fails
  c.align_heading_rad = 0.0;
  c.align_retries = 1;
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kAlign));
  ASSERT_TRUE(rig.run_to(State::kApproach, 30.0))
      << to_string(rig.state()) << ": " << rig.status().failure << " in "
      << to_string(rig.status().failed_in);
  EXPECT_EQ(rig.status().phase, Phase::kPlanning);
  EXPECT_EQ(rig.status().align_attempts, 1);
  EXPECT_EQ(rig.plan_requests(), 2);
  EXPECT_FALSE(rig.last_request().allow_direct);
  const double axle_along =
      -(c.pre_insertion_gap_m + c.retreat_m + c.tine_length_m + c.heel_offset_m);
  EXPECT_NEAR(rig.last_request().pre_insertion_along_m, axle_along, 1e-9);
  double slowest = 0.0;
  ASSERT_TRUE(rig.run_until(
      [&](const Rig& r) {
        slowest = std::min(slowest, r.truck().speed_mps);
        return r.status().phase == Phase::kLaw;
      },
      60.0));
  EXPECT_EQ(rig.plan().kind, control::ApproachKind::kManoeuvre);
  EXPECT_LT(slowest, -0.1);  // it reversed
  // On the line (the pallet at x = 5 m, facing +x), the drive axle at the manoeuvre's goal.
  const double axle_x = rig.truck().x_m - c.heel_offset_m * std::cos(rig.truck().yaw_rad);
  EXPECT_NEAR(axle_x, 5.0 + axle_along, 0.05);
  EXPECT_NEAR(rig.truck().y_m, 0.0, 0.01);
  EXPECT_NEAR(rig.truck().yaw_rad, 0.0, 0.5 * std::numbers::pi / 180.0);
  ASSERT_TRUE(rig.run_to_end(60.0));
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, State::kAlign);
  EXPECT_EQ(std::string(rig.status().failure), "could not align");
  EXPECT_EQ(rig.status().align_attempts, 2);
  expect_stands_with_tines_still(rig.out());
}

// The scan plane leaves the slots on the approach (a pitched tine LIDAR, 2.5 m from the face): the
// mission stops, sweeps the slot band again from there (the alignment, early), sets the tines to
// the band it finds and inserts. Without the early alignment the same run fails "pallet lost".
TEST(Mission, APalletLostNearTheFaceIsSweptForAgainBeforeFailing) {
  const auto run = [](double within_m, std::vector<State>& seen, double& tine_target_m) {
    MissionConfig c;
    c.early_align_within_m = within_m;
    Rig rig(c);
    rig.band_rise_m = 0.06;
    rig.band_rise_within_m = 2.5;
    EXPECT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
    EXPECT_TRUE(rig.run_until(
        [&](const Rig& r) {
          if (seen.empty() || seen.back() != r.state()) seen.push_back(r.state());
          if (r.state() == State::kInsert) tine_target_m = r.status().tine_target_m;
          return !r.mission().running();
        },
        120.0));
    return rig.status();
  };
  std::vector<State> seen;
  double target = 0.0;
  const MissionStatus done = run(MissionConfig{}.early_align_within_m, seen, target);
  ASSERT_EQ(done.state, State::kDone) << done.failure << " in " << to_string(done.failed_in);
  const std::vector<State> expected{State::kScan, State::kApproach, State::kAlign, State::kInsert,
                                    State::kLift, State::kBackOut,  State::kLower, State::kDone};
  EXPECT_EQ(seen, expected);
  // The tines at the middle of the risen band: plane 25 mm below the tine top, band 0.082-0.160.
  const double plane_mid = 0.5 * (0.022 + 0.100) + 0.06;
  EXPECT_NEAR(target - MissionConfig{}.scan_plane_below_tine_top_m, plane_mid, 0.01);

  std::vector<State> seen_off;
  const MissionStatus lost = run(0.0, seen_off, target);
  EXPECT_EQ(lost.state, State::kFailed);
  EXPECT_EQ(lost.failed_in, State::kApproach);
  EXPECT_EQ(std::string(lost.failure), "pallet lost");
}

// Lost near the face, and the early sweep finds no pallet either: "pallet lost", standing, not an
// insertion on the old estimate.
TEST(Mission, AnEarlySweepThatFindsNoPalletFailsWithPalletLost) {
  Rig rig;
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_until(
      [](const Rig& r) {
        return r.status().phase == Phase::kLaw && r.status().tips_to_face_m < 2.0;
      },
      120.0));
  rig.pallet.reset();  // nothing in the scans from here on
  ASSERT_TRUE(rig.run_to_end(60.0));
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, State::kAlign);
  EXPECT_EQ(std::string(rig.status().failure), "pallet lost");
  expect_stands_with_tines_still(rig.out());
}

// ---- Every state's timeout -----------------------------------------------------------------

TEST(Mission, ScanSweepSeeingNothingFailsWithPalletNotDetected) {
  Rig rig;
  rig.pallet.reset();
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to_end(60.0));
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, State::kScan);
  EXPECT_EQ(std::string(rig.status().failure), "pallet not detected");
  // At the top of the sweep (0.2 m above the support, plus the plane's 25 mm), not at the timeout.
  EXPECT_GE(rig.truck().mast_height_m, 0.2 + 0.025 - 1e-3);
  EXPECT_LT(rig.last_s(), rig.mission().config().scan_timeout_s);
  EXPECT_EQ(rig.plan_requests(), 0);
  expect_stands_with_tines_still(rig.out());
  expect_settles(rig);
}

TEST(Mission, ScanTimeout) {
  MissionConfig c;
  c.scan_timeout_s = 1.0;  // shorter than the sweep
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  expect_times_out(rig, State::kScan, 1.0, "scan timeout");
}

TEST(Mission, TruckScanWithoutABedFailsWithTruckBedNotDetected) {
  MissionConfig c;
  c.scan_timeout_s = 1.0;  // before the bed search gives up standing (3 s) and drives nearer
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(truck_pickup(), rig.now_s()));
  rig.run(0.5);
  EXPECT_EQ(rig.status().phase, Phase::kBedSearch);
  expect_times_out(rig, State::kScan, 1.0, "truck bed not detected");
}

// The vertical LIDARs see a bed 1.6 m high: the top of a pallet and load standing flush with the
// edge of a 1.0 m bed looks like that. The sweep over 1.6 m finds nothing; the second, from the
// lowest bed (0.9 m), finds the pallet, and its slot band, not the bed estimate, sets the tines.
// Where the bed estimate is right, one sweep over it and no lower.
TEST(Mission, ABedPickupSweepsFromTheLowestBedWhenTheBedEstimateIsTheTopOfTheLoad) {
  const auto bed_at = [](double height_m) {
    estimation::BedMeasurement m;
    m.left = {4.95, 0.45};
    m.right = {4.95, -0.45};
    m.height_m = height_m;
    m.range_m = 3.0;
    return std::vector<estimation::BedMeasurement>{m};
  };
  for (const double bed_seen_m : {1.6, 1.0}) {
    SCOPED_TRACE(bed_seen_m);
    Rig rig;
    rig.beds = bed_at(bed_seen_m);
    rig.slot_low_m = 1.0 + 0.022;  // the pallet stands on a 1.0 m bed
    rig.slot_high_m = 1.0 + 0.100;
    ASSERT_TRUE(rig.mission().start(truck_pickup(), rig.now_s()));
    double lowest_in_sweep = 10.0;
    ASSERT_TRUE(rig.run_until(
        [&](const Rig& r) {
          if (r.status().phase == Phase::kSweep) {
            lowest_in_sweep = std::min(lowest_in_sweep, r.truck().mast_height_m);
          }
          return r.state() != State::kScan;
        },
        90.0));
    ASSERT_EQ(rig.state(), State::kApproach)
        << rig.status().failure << " in " << to_string(rig.status().failed_in);
    EXPECT_NEAR(rig.status().bed_height_m, bed_seen_m, 0.01);  // the bed filter's view is kept
    const MissionConfig& c = rig.mission().config();
    const double lowest_start = (bed_seen_m > 1.5 ? c.lowest_bed_m : bed_seen_m) - c.sweep_below_m +
                                c.scan_plane_below_tine_top_m;
    EXPECT_NEAR(lowest_in_sweep, lowest_start, 0.01);
    // The tine top at the slot band's middle, 25 mm above the scan plane.
    EXPECT_NEAR(rig.status().tine_target_m, 1.0 + 0.5 * (0.022 + 0.100) + 0.025, 0.005);
    // The band relative to the support: 0.122 m deck (epal-long) over the slot top it measured.
    const double support = bed_seen_m > 1.5 ? 1.1 - 0.122 : 1.0;
    EXPECT_NEAR(rig.status().batch_slot_top_m, 1.1 - support, 0.005);
    // It drives off only with the tines at their height (the mast does not move while driving).
    ASSERT_TRUE(rig.run_until([](const Rig& r) { return r.truck().speed_mps > 0.05; }, 10.0));
    EXPECT_EQ(rig.state(), State::kApproach);
    EXPECT_NEAR(rig.truck().mast_height_m, rig.status().tine_target_m, c.mast_drive_tolerance_m);
  }
}

TEST(Mission, ApproachWithoutAPlanFailsWithPlannerDidNotAnswer) {
  MissionConfig c;
  c.plan_timeout_s = 0.5;
  Rig rig(c);
  rig.deliver_plans = false;
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kApproach));
  EXPECT_EQ(rig.status().phase, Phase::kPlanning);
  EXPECT_EQ(rig.plan_requests(), 1);
  // Waiting for the plan, the truck stands.
  rig.step();
  EXPECT_FALSE(rig.out().setpoint.motion);
  EXPECT_TRUE(rig.out().active);
  expect_times_out(rig, State::kApproach, 0.5, "planner did not answer");
}

TEST(Mission, ApproachTimeout) {
  MissionConfig c;
  c.approach_timeout_s = 2.0;  // the drive to the pre-insertion pose takes about 10 s
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kApproach));
  rig.run(1.0);
  EXPECT_EQ(rig.status().phase, Phase::kLaw);
  EXPECT_TRUE(rig.out().setpoint.motion);
  EXPECT_GT(rig.truck().speed_mps, 0.05);  // it was driving when the time ran out
  expect_times_out(rig, State::kApproach, 2.0, "approach timeout");
}

TEST(Mission, AlignTimeoutFailsWithCouldNotAlign) {
  MissionConfig c;
  c.align_timeout_s = 1.0;  // the close sweep alone takes longer
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  expect_times_out(rig, State::kAlign, 1.0, "could not align");
}

TEST(Mission, InsertionTimeout) {
  MissionConfig c;
  c.insert_timeout_s = 1.5;
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kInsert));
  rig.drive_jammed = true;  // the truck does not move in
  expect_times_out(rig, State::kInsert, 1.5, "insertion timeout");
}

TEST(Mission, LiftTimeout) {
  MissionConfig c;
  c.lift_timeout_s = 0.5;
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kLift));
  rig.mast_jammed = true;
  expect_times_out(rig, State::kLift, 0.5, "lift timeout");
  EXPECT_FALSE(rig.status().carrying);
}

TEST(Mission, BackOutTimeout) {
  MissionConfig c;
  c.back_out_timeout_s = 1.0;
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kBackOut));
  rig.drive_jammed = true;
  expect_times_out(rig, State::kBackOut, 1.0, "back-out timeout");
}

TEST(Mission, LowerTimeout) {
  MissionConfig c;
  c.lower_timeout_s = 0.5;
  Rig rig(c);
  ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
  ASSERT_TRUE(rig.run_to(State::kLower));
  rig.mast_jammed = true;
  expect_times_out(rig, State::kLower, 0.5, "lower timeout");
}

TEST(Mission, PlaceWithALightLoadFailsWithNoPalletOnTheTines) {
  Rig rig;
  rig.pallet.reset();
  rig.load_kg = 12.0;  // the mast sensor: less than 20 kg on the tines
  rig.mission().set_carried(0.05, 0.8, 0.122);
  ASSERT_TRUE(rig.mission().start(ground_place(), rig.now_s()));
  rig.step();
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, State::kPlace);
  EXPECT_EQ(std::string(rig.status().failure), "no pallet on the tines");
  EXPECT_EQ(rig.plan_requests(), 0);
  expect_stands_with_tines_still(rig.out());
  expect_settles(rig);
}

TEST(Mission, PlaceTimeout) {
  MissionConfig c;
  c.place_timeout_s = 1.0;  // before the planner's own timeout (2 s)
  Rig rig(c);
  rig.pallet.reset();
  rig.load_kg = 350.0;
  rig.deliver_plans = false;
  rig.mission().set_carried(0.05, 0.8, 0.122);
  ASSERT_TRUE(rig.mission().start(ground_place(), rig.now_s()));
  rig.step();
  EXPECT_EQ(rig.state(), State::kPlace);
  EXPECT_EQ(rig.plan_requests(), 1);
  expect_times_out(rig, State::kPlace, 1.0, "place timeout");
}

// ---- Abort and the safety stop from every running state -------------------------------------

struct RunningState {
  State state;
  Action action;
};

std::string name_of(const ::testing::TestParamInfo<RunningState>& info) {
  std::string n = to_string(info.param.state);
  std::erase(n, '_');
  return n;
}

class FromEveryRunningState : public ::testing::TestWithParam<RunningState> {
 protected:
  // A mission driven into the state of the parameter.
  void reach(Rig& rig) {
    const RunningState& p = GetParam();
    if (p.action == Action::kPlace) {
      rig.pallet.reset();
      rig.load_kg = 350.0;
      rig.mission().set_carried(0.05, 0.8, 0.122);
      ASSERT_TRUE(rig.mission().start(ground_place(), rig.now_s()));
    } else {
      ASSERT_TRUE(rig.mission().start(ground_pickup(), rig.now_s()));
    }
    ASSERT_TRUE(rig.run_to(p.state)) << to_string(rig.state()) << ": " << rig.status().failure;
    rig.run(0.1);  // well inside it
    ASSERT_EQ(rig.state(), p.state);
    ASSERT_TRUE(rig.out().active);
  }
};

TEST_P(FromEveryRunningState, AbortEndsItStandingWithTheTinesStill) {
  Rig rig;
  reach(rig);
  rig.mission().abort(rig.now_s());
  rig.step();
  EXPECT_EQ(rig.state(), State::kAborted);
  EXPECT_EQ(rig.status().failed_in, GetParam().state);
  EXPECT_EQ(std::string(rig.status().failure), "aborted by the operator");
  EXPECT_FALSE(rig.mission().running());
  expect_stands_with_tines_still(rig.out());
  expect_settles(rig);
  rig.mission().abort(rig.now_s());  // aborting an ended mission changes nothing
  rig.step();
  EXPECT_EQ(rig.state(), State::kAborted);
}

TEST_P(FromEveryRunningState, SafetyNotNormalFailsWithSafetyStop) {
  Rig rig;
  reach(rig);
  rig.safety_normal = false;
  rig.step();
  EXPECT_EQ(rig.state(), State::kFailed);
  EXPECT_EQ(rig.status().failed_in, GetParam().state);
  EXPECT_EQ(std::string(rig.status().failure), "safety stop");
  expect_stands_with_tines_still(rig.out());
  rig.safety_normal = true;  // the supervisor back to normal restarts nothing
  expect_settles(rig);
  EXPECT_EQ(rig.state(), State::kFailed);
}

INSTANTIATE_TEST_SUITE_P(Mission, FromEveryRunningState,
                         ::testing::Values(RunningState{State::kScan, Action::kPickup},
                                           RunningState{State::kApproach, Action::kPickup},
                                           RunningState{State::kAlign, Action::kPickup},
                                           RunningState{State::kInsert, Action::kPickup},
                                           RunningState{State::kLift, Action::kPickup},
                                           RunningState{State::kBackOut, Action::kPickup},
                                           RunningState{State::kLower, Action::kPickup},
                                           RunningState{State::kPlace, Action::kPlace}),
                         name_of);

// ---- The perception request -----------------------------------------------------------------

TEST(Mission, PerceptionRequestFollowsTheFilter) {
  Rig rig;
  rig.step();
  EXPECT_FALSE(rig.out().perception.pallet);  // idle: nothing wanted
  EXPECT_FALSE(rig.out().perception.truck);
  const std::uint32_t idle_generation = rig.out().perception.generation;
  const Directive d = ground_pickup();
  ASSERT_TRUE(rig.mission().start(d, rig.now_s()));
  rig.step();
  {
    // Scanning, nothing known yet: the directive's VOI, any face orientation, no truck.
    const perception::PerceptionRequest& p = rig.out().perception;
    EXPECT_EQ(rig.state(), State::kScan);
    EXPECT_TRUE(p.pallet);
    EXPECT_FALSE(p.truck);
    EXPECT_NE(p.generation, idle_generation);
    EXPECT_DOUBLE_EQ(p.voi_site.x_m, d.voi.x_m);
    EXPECT_DOUBLE_EQ(p.voi_site.y_m, d.voi.y_m);
    EXPECT_DOUBLE_EQ(p.voi_radius_m, d.voi_radius_m);
    EXPECT_FALSE(p.has_yaw);
    EXPECT_DOUBLE_EQ(p.vehicle.x_m, rig.truck().x_m);
  }
  bool scan_ok = true;
  ASSERT_TRUE(rig.run_until(
      [&](const Rig& r) {
        if (r.state() == State::kScan) {
          const perception::PerceptionRequest& p = r.out().perception;
          scan_ok = scan_ok && p.pallet && !p.truck && !p.has_yaw && p.voi_site.x_m == d.voi.x_m;
        }
        return r.state() == State::kApproach;
      },
      30.0));
  EXPECT_TRUE(scan_ok);
  ASSERT_TRUE(rig.status().pallet_estimate);
  // Approaching with the filter's estimate: the VOI around it, only faces turned like it.
  bool approach_ok = true;
  ASSERT_TRUE(rig.run_until(
      [&](const Rig& r) {
        if (r.state() == State::kApproach) {
          const perception::PerceptionRequest& p = r.out().perception;
          const geometry::Pose2 face = r.mission().pallet_filter().face();
          approach_ok = approach_ok && p.pallet && !p.truck && p.has_yaw &&
                        p.voi_site.x_m == face.x_m && p.voi_site.y_m == face.y_m &&
                        p.voi_radius_m == r.mission().config().track_voi_radius_m &&
                        p.yaw_site_rad == face.yaw_rad;
        }
        return r.state() != State::kApproach;
      },
      60.0));
  EXPECT_TRUE(approach_ok);
  EXPECT_GT(rig.status().pallet_accepted, 50U);  // the approach's detections went in
  EXPECT_NEAR(rig.out().perception.voi_site.x_m, 5.0, 1e-3);
  EXPECT_NEAR(rig.out().perception.yaw_site_rad, 0.0, 1e-3);
  // Inserting: detection stops once the tine LIDAR is closer than 0.5 m to the face.
  ASSERT_TRUE(rig.run_to(State::kInsert));
  EXPECT_TRUE(rig.out().perception.pallet);
  ASSERT_TRUE(rig.run_until(
      [](const Rig& r) {
        return r.status().tips_to_face_m + r.mission().config().tine_lidar_behind_tips_m <
               r.mission().config().min_detection_range_m;
      },
      30.0));
  EXPECT_FALSE(rig.out().perception.pallet);
  ASSERT_TRUE(rig.run_to_end());
  EXPECT_EQ(rig.state(), State::kDone);
  EXPECT_FALSE(rig.out().perception.pallet);
  EXPECT_FALSE(rig.out().perception.truck);
}

TEST(Mission, PerceptionRequestAsksForTheTruckOnlyOnTruckMissions) {
  Rig ground;
  ASSERT_TRUE(ground.mission().start(ground_pickup(), ground.now_s()));
  ground.run(1.0);
  EXPECT_EQ(ground.state(), State::kScan);
  EXPECT_FALSE(ground.out().perception.truck);

  Rig truck;
  ASSERT_TRUE(truck.mission().start(truck_pickup(), truck.now_s()));
  truck.step();
  {
    // The bed's prior from the VOI: the edge about 0.5 m before it, in the vehicle's frame.
    const perception::PerceptionRequest& p = truck.out().perception;
    EXPECT_EQ(truck.state(), State::kScan);
    EXPECT_TRUE(p.truck);
    EXPECT_TRUE(p.pallet);
    EXPECT_LT(p.bed_prior.distance_min_m, 4.5);
    EXPECT_GT(p.bed_prior.distance_max_m, 4.5);
    EXPECT_LT(p.bed_prior.height_min_m, truck.mission().config().bed_prior.nominal_height_m);
    EXPECT_GT(p.bed_prior.height_max_m, truck.mission().config().bed_prior.nominal_height_m);
  }
  truck.run(1.0);
  EXPECT_TRUE(truck.out().perception.truck);
  truck.mission().abort(truck.now_s());
  truck.step();
  EXPECT_FALSE(truck.out().perception.truck);
  EXPECT_FALSE(truck.out().perception.pallet);
}

// ---- A place near a bed's corner ------------------------------------------------------------

// The bed's rear edge at x = 4.4, its right corner at y = -0.6, the VOI 0.5 m inside it. Standing
// in front of the VOI the right plane (0.7 m right of the axis) is past the corner and sees the
// bed's side 0.6 m behind the edge, so the line is not found standing there; the truck drives
// towards the VOI moved left, and once both planes are on the rear face the target is moved
// left too: the right plane crosses the edge the margin inside the corner, the pallet's centre
// still inside the VOI.
TEST(Mission, APlaceNearABedsCornerKeepsBothPlanesOnTheRearFace) {
  const MissionConfig c;
  Rig rig(c);
  rig.pallet.reset();
  rig.load_kg = 350.0;
  rig.mission().set_carried(0.05, 0.8, 0.122);
  Directive d;
  d.action = Action::kPlace;
  d.support = Support::kTruck;
  d.voi = {4.9, -0.1};
  d.voi_radius_m = 0.6;
  ASSERT_TRUE(rig.mission().start(d, rig.now_s()));
  estimation::BedMeasurement past;
  past.height_m = 1.2;
  past.range_m = 4.4;
  past.left = {4.4, 0.7};
  past.right = {5.0, -0.6};
  rig.beds = {past};
  rig.run(0.08);  // 8 pairs: fewer than the 15 that would start the line from one of them
  rig.beds.clear();
  const estimation::TruckBedFilter& bed = rig.mission().bed_filter();
  EXPECT_FALSE(bed.line_fixed());
  ASSERT_TRUE(bed.corner(estimation::BedSide::kRight));
  EXPECT_FALSE(bed.corner(estimation::BedSide::kLeft));
  // After the bed search's wait, a drive towards the VOI moved left (the first drive, to 5 m,
  // has nothing to do: the VOI is 4.9 m away).
  ASSERT_TRUE(rig.run_until(
      [](const Rig& r) { return r.status().phase == Phase::kToVoi && r.truck().speed_mps > 0.1; },
      20.0));
  ASSERT_TRUE(
      rig.run_until([](const Rig& r) { return r.status().phase == Phase::kBedSearch; }, 30.0));
  EXPECT_NEAR(rig.truck().x_m, c.bed_reaim_m, 0.1);
  EXPECT_GT(rig.truck().yaw_rad, 0.005);  // turned left, away from the corner
  EXPECT_GT(rig.truck().y_m, 0.0);
  estimation::BedMeasurement face = past;
  face.left = {4.4, 0.9};
  face.right = {4.4, -0.5};
  rig.beds = {face};
  ASSERT_TRUE(
      rig.run_until([](const Rig& r) { return r.status().phase != Phase::kBedSearch; }, 10.0));
  EXPECT_EQ(rig.status().phase, Phase::kPlanning) << rig.status().failure;
  ASSERT_TRUE(bed.corner(estimation::BedSide::kRight));
  EXPECT_NEAR(bed.corner(estimation::BedSide::kRight)->y_m, -0.6, 1e-3);
  const geometry::Pose2 target = rig.status().set_down_target;
  EXPECT_NEAR(target.yaw_rad, 0.0, 1e-3);
  EXPECT_NEAR(target.x_m, 4.4 - c.bed_edge_clearance_m + 0.05, 1e-3);
  // The right plane the margin inside the corner: the target moved 0.3 m left of the VOI's foot.
  EXPECT_NEAR(target.y_m, -0.6 + c.bed_corner_margin_m - c.vertical_right_y_m, 1e-3);
  EXPECT_NEAR(target.y_m - d.voi.y_m, 0.3, 1e-3);
  const double centre_x = target.x_m + 0.4;  // the pallet's centre: half its 0.8 m depth in
  EXPECT_LT(std::hypot(centre_x - d.voi.x_m, target.y_m - d.voi.y_m),
            d.voi_radius_m - c.voi_inside_margin_m);
}

// The least move along the edge that keeps planes at +-0.7 m a margin of 0.1 m inside the corners.
TEST(ShiftInsideCorners, KnownAnswers) {
  const std::optional<double> none;
  EXPECT_DOUBLE_EQ(shift_inside_corners(1.0, -0.4, none, none, 0.1, 0.5), 0.0);
  // Right corner at -0.6, the truck's axis at -0.1: its right plane 0.2 past it with the margin.
  EXPECT_NEAR(shift_inside_corners(0.6, -0.8, none, -0.6, 0.1, 0.5), 0.3, 1e-12);
  EXPECT_NEAR(shift_inside_corners(0.6, -0.8, none, -0.6, 0.1, 0.25), 0.25, 1e-12);
  EXPECT_NEAR(shift_inside_corners(0.8, -0.6, 0.6, none, 0.1, 0.5), -0.3, 1e-12);
  // Already inside: no move.
  EXPECT_DOUBLE_EQ(shift_inside_corners(0.7, -0.7, none, -1.2, 0.1, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(shift_inside_corners(0.9, -0.5, 1.2, -1.2, 0.1, 0.5), 0.0);
  // Corners 1 m apart cannot hold planes 1.4 m apart with margins: the middle between them.
  EXPECT_NEAR(shift_inside_corners(0.8, -0.6, 0.5, -0.5, 0.1, 0.5), -0.1, 1e-12);
}

// Square to the edge the planes cross it where they are; turned, they cross it farther along,
// by the distance to it times the tangent of the turn.
TEST(PlaneCrossings, KnownAnswers) {
  const PlaneCrossings square = plane_crossings({0.0, 0.3, 0.0}, 0.7, -0.7, 0.0, 5.0);
  EXPECT_NEAR(square.left_m, 1.0, 1e-12);
  EXPECT_NEAR(square.right_m, -0.4, 1e-12);
  const double a = 0.2;
  const PlaneCrossings turned = plane_crossings({0.0, 0.0, a}, 0.7, -0.7, 0.0, 5.0);
  EXPECT_NEAR(turned.left_m, 0.7 * std::cos(a) + (5.0 + 0.7 * std::sin(a)) * std::tan(a), 1e-12);
  EXPECT_NEAR(turned.right_m, -0.7 * std::cos(a) + (5.0 - 0.7 * std::sin(a)) * std::tan(a), 1e-12);
  // The same truck and edge turned together by a quarter: the same crossings.
  const double q = 0.5 * std::numbers::pi;
  const PlaneCrossings rotated = plane_crossings({0.0, 0.0, a + q}, 0.7, -0.7, q, 5.0);
  EXPECT_NEAR(rotated.left_m, turned.left_m, 1e-12);
  EXPECT_NEAR(rotated.right_m, turned.right_m, 1e-12);
}

// ---- tines_fit ------------------------------------------------------------------------------

TEST(TinesFit, KnownAnswers) {
  const MissionConfig c;
  ASSERT_DOUBLE_EQ(c.tine_spread_m, 0.528);
  // EPAL long face: 120 mm tines at +-264 mm inside 382.5 mm openings at +-263.75 mm.
  EXPECT_TRUE(tines_fit(epal_long_face(), c.tine_spread_m, c.tine_width_m, 0.01));
  // EPAL short face: 227.5 mm openings at +-186.25 mm; the outer tine edge (0.324 m) is past the
  // opening's outer edge (0.300 m).
  EXPECT_FALSE(tines_fit(epal_short_face(), c.tine_spread_m, c.tine_width_m, 0.01));
  // ... which a 0.372 m spread (centred in them) would fit.
  EXPECT_TRUE(tines_fit(epal_short_face(), 0.3725, c.tine_width_m, 0.0));
  // GMA 40 in face: wide openings.
  EXPECT_TRUE(tines_fit(gma_face(), c.tine_spread_m, c.tine_width_m, 0.01));
  // Tines 420 mm wide overhang a 382.5 mm opening by 19 mm on a side: within a 20 mm tolerance,
  // not within 10 mm.
  EXPECT_FALSE(tines_fit(epal_long_face(), c.tine_spread_m, 0.42, 0.01));
  EXPECT_TRUE(tines_fit(epal_long_face(), c.tine_spread_m, 0.42, 0.02));
}

}  // namespace
}  // namespace forklift::mission
