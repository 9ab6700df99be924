// A short Monte-Carlo campaign in CI: the daemon's loop, mission, filters, detectors and
// supervisor against the simulated truck, LIDARs and pallet, lock-step on virtual time
// (app/campaign.hpp). Asserts what must hold whatever the tuning: failures are safe (no contact,
// a named reason), most trials succeed with centimetre errors, a trial is deterministic from its
// seed, and the calibration finds a tine LIDAR's mounting error. The full campaigns and their
// figures are in docs/closed-loop.md.
#include "app/campaign.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "geometry/pose2.hpp"
#include "sim/lidar_model.hpp"
#include "sim/ray_caster.hpp"

namespace forklift::app {
namespace {

using geometry::kDegToRad;

std::vector<CampaignScenario> ground(int per_type) {
  std::vector<CampaignScenario> out;
  for (const CampaignScenario& c : default_campaign(0)) {
    if (c.name != "campaign_ground_epal" && c.name != "campaign_ground_gma") continue;
    CampaignScenario s = c;
    s.trials = per_type;
    out.push_back(std::move(s));
  }
  return out;
}

TEST(Campaign, ShortGroundCampaignSucceedsAndFailsSafely) {
  CampaignOptions options;
  options.seed = 42;
  options.jobs = 2;
  const std::vector<TrialRecord> records = run_campaign(ground(10), options);
  ASSERT_EQ(records.size(), 20U);
  int successes = 0;
  for (const TrialRecord& r : records) {
    SCOPED_TRACE(testing::Message() << "trial " << r.trial << " (" << r.scenario << ")");
    EXPECT_FALSE(r.pallet_contact);  // a failure must stop before the tines touch anything
    EXPECT_EQ(r.failure_reason.rfind("truck contact", 0), std::string::npos);
    if (!r.success) {
      EXPECT_FALSE(r.failure_reason.empty());
      EXPECT_FALSE(r.failure_state.empty());
      continue;
    }
    ++successes;
    ASSERT_TRUE(r.measured);
    EXPECT_LT(std::abs(r.lateral_error_m), 0.02);
    EXPECT_LT(std::abs(r.heading_error_rad), 1.0 * kDegToRad);
    EXPECT_GT(r.trajectory.size(), 100U);
  }
  EXPECT_GE(successes, 16);
}

TEST(Campaign, ATrialIsDeterministicFromItsSeed) {
  const CampaignScenario base = ground(1).front();
  const std::uint64_t seed = trial_seed(7, 3);
  const sim::Scenario s = sim::randomized(base.scenario, seed);
  const TrialRecord a = run_trial(s, 3, seed, TrialOptions{});
  const TrialRecord b = run_trial(s, 3, seed, TrialOptions{});
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.failure_reason, b.failure_reason);
  EXPECT_EQ(a.sim_s, b.sim_s);
  EXPECT_EQ(a.lateral_error_m, b.lateral_error_m);
  EXPECT_EQ(a.heading_error_rad, b.heading_error_rad);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  EXPECT_EQ(a.trajectory.back().x_m, b.trajectory.back().x_m);
}

// The yaw error a truck with this noise seed's tine LIDAR has (drawn as the simulator draws it).
double mounting_yaw_error(const sim::Scenario& s) {
  const sim::Scene empty;
  const sim::RayCaster caster(empty);
  const sim::LidarModel model(caster, s.noise, 0);
  const Eigen::Matrix3d r = model.extrinsic_error().linear();
  return std::atan2(r(1, 0), r(0, 0));
}

TEST(Campaign, CalibrationFindsTheTineLidarsMountingError) {
  sim::Scenario s = ground(1).front().scenario;
  s.noise.extrinsic_yaw_sigma_deg = 0.4;
  // A truck with a clear error to find (the first seed drawing one of more than 0.3 deg).
  s.noise.seed = 1;
  while (std::abs(mounting_yaw_error(s)) < 0.3 * kDegToRad) ++s.noise.seed;
  const CalibrationOutcome c = run_calibration(s, s.noise.seed, TrialOptions{});
  ASSERT_TRUE(c.ok) << c.failure;
  EXPECT_GT(std::abs(c.true_yaw_error_rad), 0.05 * kDegToRad);  // there is an error to find
  EXPECT_LT(std::abs(c.yaw_error_rad), 0.15 * kDegToRad);
  EXPECT_LT(std::abs(c.y_error_m), 0.006);
}

}  // namespace
}  // namespace forklift::app
