// Regression scans: scans of the conditions the detector used to miss (issue 11; every file
// fails with the face runs and the overlap rule switched off), each with what was really there.
// tests/data/perception_regression/CONDITION.jsonl holds scan lines written by `forkliftctl sim
// eval-perception --condition CONDITION --out` (docs/perception.md), with their "voi", "truth" (the
// front-face centre, yaw and width in the sensor frame, or null where there is no pallet) and
// "other_pallets". The detector must find the truth and nothing else.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "geometry/pose2.hpp"
#include "perception/pallet_detector.hpp"
#include "perception/scan_file.hpp"

namespace forklift::perception {
namespace {

using geometry::kDegToRad;

std::filesystem::path data_dir() {
  return std::filesystem::path(FORKLIFT_SOURCE_DIR) / "tests/data/perception_regression";
}

void check_file(const std::string& name, bool with_voi) {
  const std::filesystem::path path = data_dir() / (name + ".jsonl");
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  PalletDetector detector;
  std::string text;
  int lines = 0;
  while (std::getline(in, text)) {
    ++lines;
    SCOPED_TRACE(path.string() + ":" + std::to_string(lines));
    std::string error;
    const auto rec = parse_scan_line(text, error);
    ASSERT_TRUE(rec) << error;
    const auto j = nlohmann::json::parse(text);
    ASSERT_TRUE(j.contains("truth"));
    if (with_voi) {
      ASSERT_TRUE(rec->voi);
      const PalletDetection d = detector.detect(*rec->scan, *rec->voi);
      if (j["truth"].is_null()) {
        EXPECT_FALSE(d.detected) << "a " << d.classification.type << " at " << d.x_m << ", "
                                 << d.y_m;
        continue;
      }
      ASSERT_TRUE(d.detected) << d.reason;
      EXPECT_NEAR(d.x_m, j["truth"]["x"].get<double>(), 0.03);
      EXPECT_NEAR(d.y_m, j["truth"]["y"].get<double>(), 0.03);
      EXPECT_NEAR(
          std::remainder(d.yaw_rad - j["truth"]["yaw"].get<double>(), 2.0 * std::numbers::pi), 0.0,
          1.5 * kDegToRad);
      EXPECT_NEAR(d.width_m, j["truth"]["width"].get<double>(), 0.04);
      continue;
    }
    // Without a VOI: every pallet there is found, and nothing that is not one.
    const auto all = detector.detect_all(*rec->scan);
    std::vector<Vec2> truths;
    if (!j["truth"].is_null()) truths.emplace_back(j["truth"]["x"], j["truth"]["y"]);
    for (const auto& o : j["other_pallets"]) truths.emplace_back(o[0], o[1]);
    for (const Vec2& t : truths) {
      bool found = false;
      for (const auto& d : all) found = found || (Vec2{d.x_m, d.y_m} - t).norm() < 0.05;
      EXPECT_TRUE(found) << "the pallet at " << t.transpose() << " was not found";
    }
    for (const auto& d : all) {
      bool real = false;
      for (const Vec2& t : truths) real = real || (Vec2{d.x_m, d.y_m} - t).norm() < 0.3;
      EXPECT_TRUE(real) << "a " << d.classification.type << " at " << d.x_m << ", " << d.y_m;
    }
  }
  EXPECT_GT(lines, 0) << path;
}

// Rack uprights beside the pallet were taken into its face ("width out of bounds").
TEST(RegressionScans, RackUprightsBesideThePallet) {
  check_file("rack", true);
}

// A neighbour's column across a small gap joined the face ("slots not symmetric").
TEST(RegressionScans, ANeighbourBesideThePallet) {
  check_file("neighbour", true);
}

// Three posts of a fence were a pallet (a false positive with the VOI on the fence): these six
// are scans the detector before the face runs took for a pallet.
TEST(RegressionScans, AFenceIsNoPallet) {
  check_file("neg-fence", true);
}

// Without a VOI a face made of one pallet's column and its neighbour's was reported.
TEST(RegressionScans, NeighboursWithoutAVoiAreTwoPallets) {
  check_file("neighbour-no-voi", false);
}

}  // namespace
}  // namespace forklift::perception
