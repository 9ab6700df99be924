#include "perception/pallet_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/alloc_counter.hpp"
#include "scene_synth.hpp"

namespace forklift::perception {
namespace {

using testing::kDeg;

double wrap(double a) {
  return std::atan2(std::sin(a), std::cos(a));
}

struct Case {
  testing::PalletModel model;
  const char* type;
  double slot_center;
  double slot_width;
};

std::vector<Case> cases() {
  return {{testing::epal_long(), "epal-long", 0.26375, 0.3825},
          {testing::epal_short(), "epal-short", 0.18625, 0.2275},
          {testing::gma(), "gma", 0.24525, 0.4555},
          {testing::block_1100(), "block", 0.245, 0.37}};
}

TEST(PalletDetector, FindsEveryTypeHeadOnWithoutNoise) {
  PalletDetector detector;
  std::mt19937_64 rng(1);
  for (const Case& c : cases()) {
    testing::Scene scene;
    scene.add_pallet(c.model, {3.0, 0.1}, 0.0);
    const auto scan = testing::render(scene, {0.0, 0.0, false}, rng);
    const auto d = detector.detect(*scan, {3.0, 0.1, 1.0});
    ASSERT_TRUE(d.detected) << c.type << ": " << d.reason << " "
                            << describe(d.classification.rejection);
    EXPECT_STREQ(d.classification.type, c.type);
    EXPECT_NEAR(d.x_m, 3.0, 0.01) << c.type;
    EXPECT_NEAR(d.y_m, 0.1, 0.01) << c.type;
    EXPECT_NEAR(d.yaw_rad, 0.0, 0.5 * kDeg) << c.type;
    EXPECT_NEAR(d.width_m, c.model.width, 0.02) << c.type;
    EXPECT_NEAR(d.left.center_m, c.slot_center, 0.02) << c.type;
    EXPECT_NEAR(d.right.center_m, -c.slot_center, 0.02) << c.type;
    EXPECT_NEAR(d.left.width_m, c.slot_width, 0.03) << c.type;
    EXPECT_NEAR(d.right.width_m, c.slot_width, 0.03) << c.type;
  }
}

TEST(PalletDetector, YawedNoisyPalletsAreFoundWithSmallErrors) {
  PalletDetector detector;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> range(1.0, 5.0), yaw(-25.0 * kDeg, 25.0 * kDeg),
      bearing(-20.0 * kDeg, 20.0 * kDeg);
  int found = 0, trials = 0;
  for (const Case& c : cases()) {
    for (int k = 0; k < 60; ++k, ++trials) {
      const double r = range(rng), b = bearing(rng), y = b + yaw(rng);
      const Vec2 face{r * std::cos(b), r * std::sin(b)};
      testing::Scene scene;
      scene.add_pallet(c.model, face, y);
      const auto scan = testing::render(scene, {}, rng);
      const auto d = detector.detect(*scan, {face.x(), face.y(), 1.0});
      if (!d.detected) {
        ADD_FAILURE() << c.type << " r=" << r << " yaw=" << (y - b) / kDeg << ": " << d.reason
                      << " " << describe(d.classification.rejection);
        continue;
      }
      ++found;
      const Vec2 along{-std::sin(y), std::cos(y)};
      // GMA stringers are 35 mm: one or two (often mixed) returns each at 4-5 m.
      const bool gma = std::string(c.type) == "gma";
      EXPECT_LT(std::abs(along.dot(Vec2{d.x_m, d.y_m} - face)), gma ? 0.05 : 0.03)
          << c.type << " r=" << r;
      EXPECT_LT(std::abs(wrap(d.yaw_rad - y)), (gma ? 6.0 : 2.5) * kDeg) << c.type << " r=" << r;
      EXPECT_LT(std::abs(d.width_m - c.model.width), 0.05) << c.type << " r=" << r;
    }
  }
  EXPECT_GE(found, trials - 2);
}

// The column refit: on stringer faces at 3-5 m (one or two returns per 35 mm stringer, often
// mixed, and the stringer sides seen through the slots), the line through each column's front
// gives a much smaller yaw error than the consensus line over all returns. Block faces do not use
// it, so their results are the same. Same scans for both settings.
TEST(PalletDetector, ColumnRefitReducesYawErrorOnStringerFaces) {
  PalletDetectorConfig with, without;
  without.refit_columns = false;
  PalletDetector a(with), b(without);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> range(3.0, 5.0), yaw(-25.0 * kDeg, 25.0 * kDeg),
      bearing(-20.0 * kDeg, 20.0 * kDeg);
  const auto p95 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(0.95 * static_cast<double>(v.size() - 1))];
  };
  for (const Case& c : {cases()[2], cases()[1]}) {  // gma, epal-short
    std::vector<double> ea, eb;
    const bool gma = std::string(c.type) == "gma";
    for (int k = 0; k < 300; ++k) {
      const double r = range(rng), br = bearing(rng), y = br + yaw(rng);
      const Vec2 face{r * std::cos(br), r * std::sin(br)};
      testing::Scene scene;
      scene.add_pallet(c.model, face, y);
      const auto scan = testing::render(scene, {}, rng);
      const auto da = a.detect(*scan, {face.x(), face.y(), 1.0});
      const auto db = b.detect(*scan, {face.x(), face.y(), 1.0});
      if (!da.detected || !db.detected) continue;
      ea.push_back(std::abs(wrap(da.yaw_rad - y)) / kDeg);
      eb.push_back(std::abs(wrap(db.yaw_rad - y)) / kDeg);
      if (!gma) {
        EXPECT_EQ(da.yaw_rad, db.yaw_rad) << c.type;
      }
    }
    ASSERT_GT(ea.size(), 270u) << c.type;
    if (gma) {
      // Measured here: 2.1 deg without, 1.4 deg with.
      EXPECT_LT(p95(ea), 0.75 * p95(eb)) << p95(eb);
      EXPECT_LT(p95(ea), 1.7);
    }
  }
}

TEST(PalletDetector, RejectionsNameTheFeatureAndBound) {
  PalletDetector detector;
  std::mt19937_64 rng(3);
  {
    testing::Scene scene;  // a wall: one long edge, no slots
    scene.add_wall({3.0, -3.0}, {3.0, 3.0});
    const auto scan = testing::render(scene, {0.0, 0.0, false}, rng);
    const auto d = detector.detect(*scan, {3.0, 0.0, 1.0});
    EXPECT_FALSE(d.detected);
    EXPECT_STREQ(d.reason, "width out of bounds");
    EXPECT_STREQ(d.classification.rejection.feature, "width");
    EXPECT_GT(d.features.face_width, 1.6);
    EXPECT_EQ(describe(d.classification.rejection).rfind("width out of bounds: ", 0), 0u);
  }
  {
    testing::Scene scene;  // a plain box 1.2 m wide: right width, no slots
    scene.add_box({3.4, 0.0}, 0.0, 0.4, 0.6);
    const auto scan = testing::render(scene, {0.0, 0.0, false}, rng);
    const auto d = detector.detect(*scan, {3.0, 0.0, 1.0});
    EXPECT_FALSE(d.detected);
    EXPECT_STREQ(d.classification.rejection.feature, "left slot width");
    EXPECT_EQ(d.classification.rejection.min, detector.config().classifier.slot_width.min);
  }
  {
    testing::Scene scene;
    const auto scan = testing::render(scene, {}, rng);
    const auto d = detector.detect(*scan, {3.0, 0.0, 1.0});
    EXPECT_FALSE(d.detected);
    EXPECT_STREQ(d.reason, "too few points in the volume of interest");
  }
}

TEST(PalletDetector, FindsPalletsWithoutAVolumeOfInterest) {
  PalletDetector detector;
  std::mt19937_64 rng(4);
  testing::Scene scene;
  scene.add_pallet(testing::epal_long(), {3.0, 1.2}, 10.0 * kDeg);
  scene.add_pallet(testing::gma(), {4.0, -1.5}, -15.0 * kDeg);
  scene.add_wall({7.0, -6.0}, {7.0, 6.0});
  scene.add_box({2.0, -4.0}, 0.3, 0.5, 0.5);
  const auto scan = testing::render(scene, {}, rng);
  const auto all = detector.detect_all(*scan);
  ASSERT_EQ(all.size(), 2u);
  std::vector<std::string> types;
  for (const auto& d : all) types.emplace_back(d.classification.type);
  std::sort(types.begin(), types.end());
  EXPECT_EQ(types, (std::vector<std::string>{"epal-long", "gma"}));
  for (const auto& d : all) {
    const bool epal = std::string(d.classification.type) == "epal-long";
    EXPECT_NEAR(d.x_m, epal ? 3.0 : 4.0, 0.05);
    EXPECT_NEAR(d.y_m, epal ? 1.2 : -1.5, 0.05);
  }
}

// Without a VOI a GMA's stringer sides can line up into a "face" 0.3-0.4 m behind the real one,
// closer than the merge distance: the nearer face must win, not the more typical one.
TEST(PalletDetector, WithoutAVolumeOfInterestTheNearerFaceOfAGmaWins) {
  PalletDetector detector;
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> range(3.0, 5.0), yaw(-25.0 * kDeg, 25.0 * kDeg),
      bearing(-20.0 * kDeg, 20.0 * kDeg);
  int found = 0, false_positive = 0;
  const int trials = 100;
  for (int k = 0; k < trials; ++k) {
    const double r = range(rng), b = bearing(rng), y = b + yaw(rng);
    const Vec2 face{r * std::cos(b), r * std::sin(b)};
    testing::Scene scene;
    scene.add_pallet(testing::gma(), face, y);
    const auto scan = testing::render(scene, {}, rng);
    bool hit = false;
    for (const auto& d : detector.detect_all(*scan)) {
      const bool here = std::hypot(d.x_m - face.x(), d.y_m - face.y()) < 0.1;
      hit = hit || here;
      false_positive += here ? 0 : 1;
    }
    found += hit ? 1 : 0;
  }
  EXPECT_GE(found, trials - 2);
  EXPECT_EQ(false_positive, 0);
}

// Sparse faces at 6-8 m (one return per GMA stringer): the face line found by the consensus
// search is used even when too few returns remain for its least squares refit.
TEST(PalletDetector, FindsSparseStringerFacesAtRange) {
  PalletDetector detector;
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> range(6.0, 8.0), yaw(-25.0 * kDeg, 25.0 * kDeg),
      bearing(-20.0 * kDeg, 20.0 * kDeg);
  int found = 0;
  const int trials = 200;
  for (int k = 0; k < trials; ++k) {
    const double r = range(rng), b = bearing(rng), y = b + yaw(rng);
    const Vec2 face{r * std::cos(b), r * std::sin(b)};
    testing::Scene scene;
    scene.add_pallet(testing::gma(), face, y);
    const auto scan = testing::render(scene, {}, rng);
    const auto d = detector.detect(*scan, {face.x(), face.y(), 1.0});
    found += d.detected && std::hypot(d.x_m - face.x(), d.y_m - face.y()) < 0.1 ? 1 : 0;
  }
  EXPECT_GE(found, 160);  // 194 of 200 here (146 when the refit lost the line, see the doc)
}

TEST(PalletDetector, HoughEstimatorFindsTheSameFace) {
  PalletDetectorConfig config;
  config.estimator = FaceEstimator::kHough;
  PalletDetector detector(config);
  std::mt19937_64 rng(5);
  for (const Case& c : cases()) {
    testing::Scene scene;
    scene.add_pallet(c.model, {2.5, -0.2}, 8.0 * kDeg);
    const auto scan = testing::render(scene, {0.005, 0.0, false}, rng);
    const auto d = detector.detect(*scan, {2.5, -0.2, 1.0});
    ASSERT_TRUE(d.detected) << c.type << ": " << d.reason;
    EXPECT_STREQ(d.classification.type, c.type);
    EXPECT_NEAR(d.x_m, 2.5, 0.03) << c.type;
    EXPECT_NEAR(d.y_m, -0.2, 0.03) << c.type;
    EXPECT_NEAR(d.yaw_rad, 8.0 * kDeg, 2.0 * kDeg) << c.type;
  }
  testing::Scene wall;
  wall.add_wall({3.0, -3.0}, {3.0, 3.0});
  const auto scan = testing::render(wall, {0.0, 0.0, false}, rng);
  const auto d = detector.detect(*scan, {3.0, 0.0, 1.0});
  EXPECT_FALSE(d.detected);
  EXPECT_STREQ(d.reason, kTooFewSegments);
}

// Rack uprights (0.1 m square) stand 0.08 m beside an EPAL, their fronts in its face plane:
// the face is the pallet's three columns, not the uprights too.
TEST(PalletDetector, UprightsBesideTheFaceAreNotPartOfIt) {
  PalletDetector detector;
  std::mt19937_64 rng(5);
  int found = 0;
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const double yaw = (k % 5 - 2) * 4.0 * kDeg;
    const Vec2 face{2.5 + 0.1 * k, -0.2};
    const Vec2 t{std::cos(yaw), std::sin(yaw)}, s{-t.y(), t.x()};
    scene.add_pallet(testing::epal_long(), face, yaw);
    for (double side : {1.0, -1.0}) {
      scene.add_box(face + s * (side * (0.6 + 0.08 + 0.05)) + t * 0.05, yaw + 0.5 * 3.14159265,
                    0.05, 0.05);
    }
    const auto scan = testing::render(scene, {}, rng);
    const auto d = detector.detect(*scan, {face.x() + 0.1, face.y() - 0.1, 1.0});
    if (!d.detected) continue;
    ++found;
    EXPECT_STREQ(d.classification.type, "epal-long");
    EXPECT_NEAR(d.width_m, 1.2, 0.03);
    EXPECT_NEAR(s.dot(Vec2{d.x_m, d.y_m} - face), 0.0, 0.015);
    EXPECT_NEAR(wrap(d.yaw_rad - yaw), 0.0, 1.0 * kDeg);
    EXPECT_EQ(d.face_runs, 5u);  // two uprights and three columns
  }
  EXPECT_GE(found, 19);
}

// A second EPAL in the same row, 0.1 m away: with a volume of interest on the first, the first.
TEST(PalletDetector, ANeighbourInTheRowIsNotMergedIntoTheFace) {
  PalletDetector detector;
  std::mt19937_64 rng(6);
  int found = 0;
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const Vec2 face{3.0, 0.1 * (k % 4)};
    const double side = k % 2 == 0 ? 1.0 : -1.0;
    scene.add_pallet(testing::epal_long(), face, 0.0);
    scene.add_pallet(testing::epal_long(), face + Vec2{0.02, side * 1.3}, 2.0 * kDeg);
    const auto scan = testing::render(scene, {}, rng);
    const auto d = detector.detect(*scan, {face.x(), face.y() + side * 0.15, 1.0});
    if (!d.detected) continue;
    ++found;
    EXPECT_NEAR(d.y_m, face.y(), 0.015) << k;
    EXPECT_NEAR(d.width_m, 1.2, 0.03) << k;
    EXPECT_NEAR(d.yaw_rad, 0.0, 1.0 * kDeg) << k;
    EXPECT_GE(d.face_runs, 4u);
  }
  EXPECT_GE(found, 19);
}

// A fence of 0.05 m posts every 0.4 m looks like a GMA face (35-50 mm columns, 0.35-0.46 m
// slots) three posts at a time; it repeats on both sides, a pallet does not.
TEST(PalletDetector, AFenceIsNotAPallet) {
  PalletDetector detector;
  std::mt19937_64 rng(7);
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const double x = 2.0 + 0.2 * k;
    for (double y = -2.0 + 0.01 * k; y < 2.0; y += 0.45) scene.add_box({x, y}, 0.0, 0.025, 0.025);
    const auto scan = testing::render(scene, {}, rng);
    const auto d = detector.detect(*scan, {x, 0.0, 1.0});
    EXPECT_FALSE(d.detected) << k << ": " << d.classification.type << " width " << d.width_m;
    EXPECT_GT(d.face_runs, 3u);
  }
}

// A stringer pallet seen 45-60 deg off its face normal: the stringers' sides, long dense lines
// through the slots, win the head-on sweep's orientation consensus over the column fronts' few
// returns. The oblique sweeps find the face, in its place; with them turned off it is missed.
TEST(PalletDetector, AGmaSeenObliquelyIsFoundByTheObliqueSweeps) {
  PalletDetectorConfig head_on_only;
  head_on_only.oblique_offset_rad = 0.0;
  PalletDetector detector, head_on(head_on_only);
  std::mt19937_64 rng(11);
  int found = 0, found_head_on = 0;
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const Vec2 face{2.8 + 0.04 * k, 0.1 - 0.01 * k};
    const double side = k % 2 == 0 ? 1.0 : -1.0;
    const double off_sight = (45.0 + 0.75 * k) * kDeg;
    const double yaw = std::atan2(face.y(), face.x()) + side * off_sight;
    scene.add_pallet(testing::gma(), face, yaw);
    const auto scan = testing::render(scene, {}, rng);
    const Voi voi{face.x(), face.y() + 0.1, 1.0};
    const bool seen_head_on = head_on.detect(*scan, voi).detected;
    found_head_on += seen_head_on ? 1 : 0;
    const auto d = detector.detect(*scan, voi);
    if (!d.detected) continue;
    ++found;
    EXPECT_EQ(d.oblique, !seen_head_on) << k;
    EXPECT_EQ(std::string(d.classification.type), "gma") << k;
    EXPECT_NEAR(d.x_m, face.x(), 0.03) << k;
    EXPECT_NEAR(d.y_m, face.y(), 0.03) << k;
    EXPECT_NEAR(wrap(d.yaw_rad - yaw), 0.0, 1.5 * kDeg) << k;
  }
  EXPECT_GE(found, 15);
  EXPECT_LE(found_head_on, 5);
}

// The fence seen at 30-45 deg: where its periodic columns are refused head-on, that refusal is
// not second-guessed by a sweep started elsewhere, so the oblique sweeps add no false positive.
// (Head-on, 4 of these 20 still pass for a pallet: the periodic rule's known weakness at an
// angle, in docs/perception.md.)
TEST(PalletDetector, TheObliqueSweepsAddNoFalsePositiveOnAFenceAtAnAngle) {
  PalletDetectorConfig head_on_only;
  head_on_only.oblique_offset_rad = 0.0;
  PalletDetector detector, head_on(head_on_only);
  std::mt19937_64 rng(12);
  int false_positives = 0;
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const double yaw = (k % 2 == 0 ? 1.0 : -1.0) * (30.0 + 0.75 * k) * kDeg;
    const Vec2 centre{1.4 + 0.1 * k, 0.0};
    const Vec2 along{-std::sin(yaw), std::cos(yaw)};
    for (double s = -2.0 + 0.01 * k; s < 2.0; s += 0.45) {
      scene.add_box(centre + along * s, yaw, 0.025, 0.025);
    }
    const auto scan = testing::render(scene, {}, rng);
    const Voi voi{centre.x(), centre.y(), 1.0};
    const auto d = detector.detect(*scan, voi);
    EXPECT_EQ(d.detected, head_on.detect(*scan, voi).detected) << k;
    EXPECT_FALSE(d.oblique) << k;
    false_positives += d.detected ? 1 : 0;
  }
  EXPECT_LE(false_positives, 4);
}

// Two EPALs side by side, 0.1-0.3 m apart, no volume of interest: two faces, each in its place,
// and no third one made of a column of each.
TEST(PalletDetector, WithoutAVolumeOfInterestNeighboursAreTwoFacesNotThree) {
  PalletDetector detector;
  std::mt19937_64 rng(8);
  int both = 0;
  for (int k = 0; k < 20; ++k) {
    testing::Scene scene;
    const double gap = 0.1 + 0.01 * k;
    const Vec2 a{3.0 + 0.05 * k, -0.2}, b{a.x() + 0.03, a.y() + 1.2 + gap};
    scene.add_pallet(testing::epal_long(), a, 0.0);
    scene.add_pallet(testing::epal_long(), b, 1.5 * kDeg);
    const auto scan = testing::render(scene, {}, rng);
    const auto all = detector.detect_all(*scan);
    int at_a = 0, at_b = 0, elsewhere = 0;
    for (const auto& d : all) {
      const Vec2 p{d.x_m, d.y_m};
      if ((p - a).norm() < 0.05) {
        ++at_a;
      } else if ((p - b).norm() < 0.05) {
        ++at_b;
      } else {
        ++elsewhere;
      }
    }
    EXPECT_EQ(elsewhere, 0) << k;
    EXPECT_LE(at_a, 1);
    EXPECT_LE(at_b, 1);
    both += at_a == 1 && at_b == 1 ? 1 : 0;
  }
  EXPECT_GE(both, 18);
}

// A broken block: one front column 4 cm behind the face. The middle one broken back leaves the
// outer two as the face (the yaw holds); an outer one broken back leaves a V that one scan
// cannot resolve (which outer column is broken?), and the detection says so in its yaw sigma.
TEST(PalletDetector, ABrokenColumnIsNotTheFace) {
  PalletDetector detector;
  std::mt19937_64 rng(9);
  const auto epal_broken = [](int column) {
    testing::PalletModel m = testing::epal_long();
    // The front row's blocks are the first three (t = 0.05): move one back by 4 cm.
    m.blocks[static_cast<std::size_t>(column)].t += 0.04;
    return m;
  };
  int middle_found = 0, outer_found = 0;
  for (int k = 0; k < 20; ++k) {
    const double yaw = (k % 5 - 2) * 3.0 * kDeg;
    const Vec2 face{2.5 + 0.05 * k, 0.1};
    {
      testing::Scene scene;
      scene.add_pallet(epal_broken(1), face, yaw);
      const auto d = detector.detect(*testing::render(scene, {}, rng), {face.x(), face.y(), 1.0});
      if (d.detected) {
        ++middle_found;
        EXPECT_TRUE(d.recessed_column) << k;
        EXPECT_FALSE(d.yaw_ambiguous) << k;
        EXPECT_NEAR(wrap(d.yaw_rad - yaw), 0.0, 0.6 * kDeg) << k;
      }
    }
    {
      testing::Scene scene;
      scene.add_pallet(epal_broken(k % 2 == 0 ? 0 : 2), face, yaw);
      const auto d = detector.detect(*testing::render(scene, {}, rng), {face.x(), face.y(), 1.0});
      if (d.detected) {
        ++outer_found;
        EXPECT_TRUE(d.yaw_ambiguous) << k;
        // Either reading is about atan(0.04 / 1.05) = 2.2 deg off the other's: the sigma covers
        // the true yaw.
        EXPECT_GT(d.sigma_yaw_rad, 0.8 * kDeg) << k;
        EXPECT_LT(std::abs(wrap(d.yaw_rad - yaw)), 2.5 * d.sigma_yaw_rad) << k;
      }
    }
  }
  EXPECT_GE(middle_found, 18);
  EXPECT_GE(outer_found, 18);
}

TEST(PalletDetector, DoesNotAllocatePerScan) {
  PalletDetector edge;
  PalletDetectorConfig hc;
  hc.estimator = FaceEstimator::kHough;
  PalletDetector hough(hc);
  std::mt19937_64 rng(6);
  testing::Scene scene;
  scene.add_pallet(testing::epal_long(), {3.0, 0.0}, 5.0 * kDeg);
  scene.add_wall({6.0, -6.0}, {6.0, 6.0});
  const auto scan = testing::render(scene, {}, rng);
  const Voi voi{3.0, 0.0, 1.0};
  std::uint64_t before = 0, after = 0;
  bool ok = true;
  {
    core::alloc_counter::ScopedCounting counting;
    before = core::alloc_counter::thread_count();
    for (int i = 0; i < 3; ++i) {
      ok = ok && edge.detect(*scan, voi).detected;
      ok = ok && hough.detect(*scan, voi).detected;
      ok = ok && edge.detect_all(*scan).size() == 1;
    }
    after = core::alloc_counter::thread_count();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(after, before);
}

}  // namespace
}  // namespace forklift::perception
