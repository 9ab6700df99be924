#include "perception/face_runs.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace forklift::perception {
namespace {

TEST(FaceRuns, SplitsAtGapsWiderThanTheThreshold) {
  // Three columns of an EPAL face (0.145 m blocks, 0.3825 m slots), out of order, returns every
  // 10 mm, and one dropout inside the middle block (a 20 mm gap).
  std::vector<double> along;
  for (double s = -0.600; s <= -0.455 + 1e-9; s += 0.01) along.push_back(s);
  for (double s = 0.455; s <= 0.600 + 1e-9; s += 0.01) along.push_back(s);
  for (double s = -0.0725; s <= 0.0725 + 1e-9; s += 0.01) {
    if (s < 0.0 || s > 0.01) along.push_back(s);
  }
  std::array<FaceRun, 8> runs{};
  ASSERT_EQ(split_into_runs(along, 0.03, runs), 3u);
  EXPECT_DOUBLE_EQ(runs[0].lo_m, -0.600);
  EXPECT_NEAR(runs[0].hi_m, -0.460, 1e-9);
  EXPECT_NEAR(runs[1].lo_m, -0.0725, 1e-9);
  EXPECT_NEAR(runs[1].hi_m, 0.0675, 1e-9);
  EXPECT_NEAR(runs[2].lo_m, 0.455, 1e-9);
  EXPECT_EQ(runs[0].points + runs[1].points + runs[2].points, along.size());
  // A threshold below the dropout hole splits the middle block.
  EXPECT_EQ(split_into_runs(along, 0.015, runs), 4u);  // below the hole: the block splits
}

TEST(FaceRuns, CountsRunsBeyondTheOutputButWritesOnlyWhatFits) {
  std::vector<double> along{0.0, 1.0, 2.0, 3.0, 4.0};
  std::array<FaceRun, 2> runs{};
  EXPECT_EQ(split_into_runs(along, 0.5, runs), 5u);
  EXPECT_EQ(runs[1].lo_m, 1.0);
  std::vector<double> none;
  EXPECT_EQ(split_into_runs(none, 0.5, runs), 0u);
  std::vector<double> one{7.0};
  ASSERT_EQ(split_into_runs(one, 0.5, runs), 1u);
  EXPECT_EQ(runs[0].points, 1u);
  EXPECT_EQ(runs[0].lo_m, runs[0].hi_m);
}

TEST(FaceRuns, GapGrowsWithThePointSpacing) {
  EXPECT_DOUBLE_EQ(run_gap(0.004), 0.03);    // 1 m: the floor
  EXPECT_DOUBLE_EQ(run_gap(0.035), 0.0875);  // 8 m: 2.5 spacings
  EXPECT_DOUBLE_EQ(run_gap(0.004, 0.05), 0.05);
}

}  // namespace
}  // namespace forklift::perception
