#include "perception/target_rule.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace forklift::perception {
namespace {

TargetCandidate at(double x, double y, double height = 0.1, double width = 1.2) {
  return {Vec2{x, y}, width, height};
}

TEST(TargetRule, TheUnloadingSideRowGoesFirstAndTheNearestInIt) {
  // Three rows of pallets ahead (y = +1.3, 0, -1.3), two deep each.
  const std::vector<TargetCandidate> c{at(3.0, 0.0),  at(4.3, 0.05), at(3.1, 1.3),
                                       at(4.4, 1.32), at(3.0, -1.3), at(4.2, -1.28)};
  TargetRule left;
  const TargetChoice l = choose_target(c, left);
  ASSERT_TRUE(l.index);
  EXPECT_EQ(*l.index, 2u);  // the left row, its nearer pallet
  EXPECT_EQ(l.in_windows, 6u);
  EXPECT_EQ(l.reason,
            "6 of 6 faces inside the windows; the left-most row (unloading from the "
            "left), the nearest in it");
  TargetRule right;
  right.side = UnloadSide::kRight;
  EXPECT_EQ(*choose_target(c, right).index, 4u);
}

TEST(TargetRule, WindowsExcludeTheFarSideAndOddWidths) {
  // A pallet across the truck (the other forklift's side, 3 m deeper) and a 0.8 m face.
  const std::vector<TargetCandidate> c{at(2.0, 0.5), at(5.2, 1.5), at(2.1, 1.4, 0.1, 0.8)};
  TargetRule r;
  r.depth_m = TargetWindow{1.5, 2.5};
  r.width_m = TargetWindow{1.1, 1.3};
  const TargetChoice t = choose_target(c, r);
  ASSERT_TRUE(t.index);
  EXPECT_EQ(*t.index, 0u);
  EXPECT_EQ(t.in_windows, 1u);
  r.lateral_m = TargetWindow{-0.3, 0.3};
  const TargetChoice none = choose_target(c, r);
  EXPECT_FALSE(none.index);
  EXPECT_EQ(none.reason, "none of the 3 faces is inside the windows");
  EXPECT_EQ(choose_target({}, r).reason, "no pallet face found");
}

TEST(TargetRule, TheTopOfAStackGoesFirst) {
  // Three layers of one stack (the mast sweep saw them at 0.1, 0.3 and 0.5 m) and a lone pallet
  // to the right.
  const std::vector<TargetCandidate> c{at(3.0, 0.0, 0.1), at(3.02, 0.01, 0.5), at(3.01, 0.0, 0.3),
                                       at(2.5, -1.3, 0.1)};
  const TargetChoice t = choose_target(c, TargetRule{});
  ASSERT_TRUE(t.index);
  EXPECT_EQ(*t.index, 1u);
  EXPECT_NE(t.reason.find("the top of its stack (2 below)"), std::string::npos) << t.reason;
  // Right first: the lone pallet, nearer and on that side.
  TargetRule right;
  right.side = UnloadSide::kRight;
  EXPECT_EQ(*choose_target(c, right).index, 3u);
}

TEST(TargetRule, ARowIsWithinTheTolerance) {
  // 0.4 m apart laterally: one row, the nearer wins although it is less far left.
  const std::vector<TargetCandidate> c{at(4.0, 1.0), at(3.0, 0.6)};
  EXPECT_EQ(*choose_target(c, TargetRule{}).index, 1u);
  TargetRule narrow;
  narrow.row_tolerance_m = 0.2;
  EXPECT_EQ(*choose_target(c, narrow).index, 0u);
}

}  // namespace
}  // namespace forklift::perception
