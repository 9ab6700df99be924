#include "app/perception_eval.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <string>

namespace forklift::app {
namespace {

sim::Scenario ground_epal() {
  return sim::load_scenario(std::string(FORKLIFT_SOURCE_DIR) +
                            "/config/scenarios/ground_epal.toml");
}

PerceptionEvalOptions options(int trials) {
  PerceptionEvalOptions o;
  o.trials = trials;
  o.seed = 11;
  o.range_m = std::array<double, 2>{1.0, 5.0};
  return o;
}

TEST(PerceptionEvalConditions, NominalIsTheUnconditionedEvaluation) {
  const auto plain = run_perception_eval(ground_epal(), options(40));
  EXPECT_FALSE(plain.contains("conditions"));
  PerceptionEvalOptions o = options(40);
  o.conditions = {sim::SceneCondition::kNominal};
  const auto with = run_perception_eval(ground_epal(), o);
  ASSERT_EQ(with["conditions"].size(), 1u);
  const auto& nominal = with["conditions"][0];
  EXPECT_EQ(nominal["condition"], "nominal");
  // The condition's draws come from a stream of their own: the same trials, the same results.
  EXPECT_EQ(nominal["pallet"]["detected"], plain["pallet"]["detected"]);
  EXPECT_EQ(nominal["pallet"]["bands"], plain["pallet"]["bands"]);
  EXPECT_EQ(nominal["pallet"]["misses"], plain["pallet"]["misses"]);
  EXPECT_EQ(plain["pallet"]["within_1_5_m"]["trials"], 40);
}

TEST(PerceptionEvalConditions, NegativesCountOnlyFalsePositives) {
  PerceptionEvalOptions o = options(30);
  o.conditions = {sim::SceneCondition::kFence, sim::SceneCondition::kTwoCrates};
  const auto r = run_perception_eval(ground_epal(), o);
  ASSERT_EQ(r["conditions"].size(), 2u);
  for (const auto& c : r["conditions"]) {
    EXPECT_TRUE(c["negative"].get<bool>());
    EXPECT_FALSE(c.contains("pallet")) << c["condition"];  // nothing there to detect
    EXPECT_EQ(c["scans"], 30);
    EXPECT_LE(c["false_positive_scans"].get<int>(), 30);
  }
}

TEST(PerceptionEvalConditions, ANeighbourFoundWithoutAVoiIsNotAFalsePositive) {
  PerceptionEvalOptions o = options(40);
  o.use_voi = false;
  o.conditions = {sim::SceneCondition::kNeighbour};
  const auto r = run_perception_eval(ground_epal(), o);
  const auto& c = r["conditions"][0];
  EXPECT_FALSE(c["negative"].get<bool>());
  EXPECT_GT(c["other_pallet_scans"].get<int>(), 0);
  EXPECT_EQ(c["pallet"]["trials"], 40);
  // Every scan has two or three pallets: each is counted in the multi-pallet figures.
  const auto& m = c["multi_pallet"];
  EXPECT_EQ(m["scans"], 40);
  EXPECT_LE(m["all_found"].get<int>(), c["other_pallet_scans"].get<int>());
  EXPECT_GT(m["target_right"].get<int>(), 20);
  EXPECT_LE(m["target_right"].get<int>(), 40);
}

TEST(PerceptionEvalConditions, TheTableHasOneLinePerCondition) {
  PerceptionEvalOptions o = options(10);
  o.conditions = {sim::SceneCondition::kNominal, sim::SceneCondition::kRack,
                  sim::SceneCondition::kStackEdgeOn};
  const std::string table = conditions_table(run_perception_eval(ground_epal(), o));
  std::istringstream in(table);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("condition", 0), 0u) << line;
  for (const char* name : {"nominal", "rack", "neg-stack-edge-on"}) {
    ASSERT_TRUE(std::getline(in, line));
    EXPECT_EQ(line.rfind(name, 0), 0u) << line;
    EXPECT_NE(line.find(" 10 "), std::string::npos) << line;  // the scans
  }
  EXPECT_FALSE(std::getline(in, line));
}

}  // namespace
}  // namespace forklift::app
