#include "perception/batch_detector.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

namespace forklift::perception {
namespace {

PalletDetection at(double x, double y, double yaw) {
  PalletDetection d;
  d.detected = true;
  d.x_m = x, d.y_m = y, d.yaw_rad = yaw, d.width_m = 1.2;
  d.left = {0.26, 0.38};
  d.right = {-0.26, 0.38};
  return d;
}

PalletDetection none() {
  return PalletDetection{};
}

TEST(BatchDetector, AveragesAConsistentRunAndReportsTheSlotBand) {
  BatchDetector batch;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  batch.add(0.00, none());
  batch.add(0.15, none());
  for (double h = 0.03; h < 0.125; h += 0.02) {
    batch.add(h, at(3.0 + noise(rng), 0.2 + noise(rng), 0.05 + noise(rng)));
  }
  batch.add(0.20, at(3.5, 0.2, 0.05));  // the load above: not contiguous with the run
  const BatchResult r = batch.evaluate();
  ASSERT_TRUE(r.detected) << r.reason;
  EXPECT_EQ(r.used, 5u);
  EXPECT_NEAR(r.slot_bottom_m, 0.03, 1e-12);
  EXPECT_NEAR(r.slot_top_m, 0.11, 1e-9);
  EXPECT_NEAR(r.mean.x_m, 3.0, 0.015);
  EXPECT_NEAR(r.mean.y_m, 0.2, 0.015);
  EXPECT_NEAR(r.mean.yaw_rad, 0.05, 0.015);
  EXPECT_NEAR(r.mean.width_m, 1.2, 1e-12);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(r.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  // Five detections: the mean's variance is well under one scan's (0.02^2).
  EXPECT_LT(r.covariance(0, 0), 0.02 * 0.02);
}

TEST(BatchDetector, InconsistentDetectionSplitsTheRun) {
  BatchDetector batch;
  for (int i = 0; i < 3; ++i) batch.add(0.02 + 0.01 * i, at(3.0, 0.0, 0.0));
  batch.add(0.05, at(3.0, 0.4, 0.0));  // 0.4 m lateral jump: another object
  for (int i = 0; i < 4; ++i) batch.add(0.06 + 0.01 * i, at(3.0, 0.4, 0.0));
  const BatchResult r = batch.evaluate();
  ASSERT_TRUE(r.detected);
  EXPECT_EQ(r.used, 5u);
  EXPECT_NEAR(r.mean.y_m, 0.4, 1e-12);
  EXPECT_NEAR(r.slot_bottom_m, 0.05, 1e-12);
}

TEST(BatchDetector, RejectsRunsThatDoNotLookLikeSlots) {
  BatchConfig config;
  BatchDetector batch(config);
  EXPECT_STREQ(batch.evaluate().reason, "no detections");
  batch.add(0.05, at(3.0, 0.0, 0.0));
  batch.add(0.06, at(3.0, 0.0, 0.0));
  EXPECT_STREQ(batch.evaluate().reason, "too few consistent detections");
  batch.clear();
  for (int i = 0; i < 10; ++i) batch.add(0.05 * i, at(3.0, 0.0, 0.0));  // 0.45 m: a wall
  const BatchResult r = batch.evaluate();
  EXPECT_FALSE(r.detected);
  EXPECT_STREQ(r.reason, "detections span a height unlike a pallet slot");
  batch.clear();
  for (std::size_t i = 0; i < BatchDetector::kCapacity; ++i) EXPECT_TRUE(batch.add(0.0, none()));
  EXPECT_FALSE(batch.add(0.0, none()));
}

}  // namespace
}  // namespace forklift::perception
