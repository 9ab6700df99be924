#include "perception/classifier.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace forklift::perception {
namespace {

PalletFeatures features(double width, double slot_w, double slot_c) {
  PalletFeatures f;
  f.face_width = width;
  f.far_left = slot_c + slot_w / 2, f.near_left = slot_c - slot_w / 2;
  f.far_right = slot_c + slot_w / 2, f.near_right = slot_c - slot_w / 2;
  f.slot_width_left = f.slot_width_right = slot_w;
  f.slot_center_left = slot_c;
  f.slot_center_right = -slot_c;
  return f;
}

TEST(Classifier, NominalFeaturesPickTheirType) {
  const ClassifierConfig config;
  EXPECT_STREQ(classify(features(1.2, 0.3825, 0.26375), config).type, "epal-long");
  EXPECT_STREQ(classify(features(0.8, 0.2275, 0.18625), config).type, "epal-short");
  EXPECT_STREQ(classify(features(1.016, 0.4555, 0.24525), config).type, "gma");
  // 1.4 m with 0.3 m slots: only the generic block window takes it.
  const auto c = classify(features(1.4, 0.30, 0.40), config);
  EXPECT_TRUE(c.accepted);
  EXPECT_STREQ(c.type, "block");
  EXPECT_EQ(c.type_index, 3);
  EXPECT_NEAR(classify(features(1.2, 0.3825, 0.26375), config).score, 0.0, 1e-9);
}

TEST(Classifier, StageOneRejectionsNameFeatureAndBound) {
  ClassifierConfig config;
  config.face_width = {1.2, 0.9, 1.5};
  auto c = classify(features(2.3, 0.38, 0.26), config);
  EXPECT_FALSE(c.accepted);
  EXPECT_STREQ(c.rejection.feature, "width");
  EXPECT_STREQ(c.rejection.reason, "width out of bounds");
  EXPECT_STREQ(c.rejection.type, "any pallet");
  EXPECT_DOUBLE_EQ(c.rejection.value, 2.3);
  EXPECT_DOUBLE_EQ(c.rejection.min, 0.9);
  EXPECT_DOUBLE_EQ(c.rejection.max, 1.5);
  EXPECT_EQ(describe(c.rejection), "width out of bounds: 2.300 not in [0.900, 1.500] (any pallet)");

  auto f = features(1.2, 0.38, 0.26);
  f.slot_width_right = 0.05;
  c = classify(f, config);
  EXPECT_STREQ(c.rejection.feature, "right slot width");
  EXPECT_DOUBLE_EQ(c.rejection.min, config.slot_width.min);

  f = features(1.2, 0.38, 0.26);
  f.slot_center_right = -0.35;
  c = classify(f, config);
  EXPECT_STREQ(c.rejection.feature, "slot asymmetry");
  EXPECT_NEAR(c.rejection.value, -0.09, 1e-12);

  f = features(1.2, 0.38, 0.26);
  f.slot_width_left = 0.45;
  c = classify(f, config);
  EXPECT_STREQ(c.rejection.feature, "slot width difference");

  f.slot_width_left = std::nan("");
  EXPECT_STREQ(classify(f, config).rejection.feature, "left slot width");
}

// The consistency bounds grow with the point spacing on the face: hypot(bound, spacing).
TEST(Classifier, ConsistencyBoundsWidenWithThePointSpacing) {
  const ClassifierConfig config;  // asymmetry 0.05, width difference 0.06
  PalletFeatures f = features(1.2, 0.3825, 0.26375);
  f.slot_center_left += 0.065;  // asymmetry 0.065
  f.far_left += 0.065, f.near_left += 0.065;
  EXPECT_STREQ(classify(f, config).rejection.reason, "slots not symmetric");
  f.spacing_m = 0.035;  // 8 m: hypot(0.05, 0.035) = 0.061, still out
  auto c = classify(f, config);
  EXPECT_STREQ(c.rejection.reason, "slots not symmetric");
  EXPECT_NEAR(c.rejection.max, std::hypot(0.05, 0.035), 1e-12);
  f.spacing_m = 0.045;  // hypot(0.05, 0.045) = 0.0673
  EXPECT_TRUE(classify(f, config).accepted);
  ClassifierConfig fixed;
  fixed.widen_by_spacing = false;
  EXPECT_FALSE(classify(f, fixed).accepted);
  // Slot widths 0.07 apart: out at spacing 0 (bound 0.06), in at 0.04 (bound 0.0721).
  PalletFeatures w = features(1.2, 0.3825, 0.26375);
  w.slot_width_left += 0.035, w.slot_width_right -= 0.035;
  EXPECT_STREQ(classify(w, config).rejection.reason, "slot widths differ");
  w.spacing_m = 0.04;
  EXPECT_TRUE(classify(w, config).accepted);
}

TEST(Classifier, StageTwoReportsTheTypeThatGotFurthest) {
  ClassifierConfig config;
  config.types = {{"epal-long", {1.2, 1.15, 1.25}, {0.38, 0.33, 0.43}, {0.26, 0.23, 0.29}}};
  // Width and slot widths fit EPAL, the slot centres do not.
  const auto c = classify(features(1.2, 0.38, 0.20), config);
  EXPECT_FALSE(c.accepted);
  EXPECT_STREQ(c.rejection.type, "epal-long");
  EXPECT_STREQ(c.rejection.feature, "left slot center");
  EXPECT_DOUBLE_EQ(c.rejection.min, 0.23);
  config.types.clear();
  EXPECT_STREQ(classify(features(1.2, 0.38, 0.26), config).rejection.reason,
               "no pallet types configured");
}

}  // namespace
}  // namespace forklift::perception
