#include "vehicle/bus_off_policy.hpp"

#include <gtest/gtest.h>

namespace forklift::vehicle {
namespace {

// Steps the policy every 10 ms from `from_s` to `to_s` with the controller in state `off`;
// returns the first time the policy's answer differed from `off`, or -1.
double run(BusOffPolicy& p, double from_s, double to_s, bool off) {
  double first = -1.0;
  for (double t = from_s; t < to_s - 1e-9; t += 0.01) {
    if (p.step(off, t) != off && first < 0.0) first = t;
  }
  return first;
}

TEST(BusOffPolicy, HealthyBusIsNeverOff) {
  BusOffPolicy p;
  EXPECT_EQ(run(p, 0.0, 5.0, false), -1.0);
  EXPECT_EQ(p.episodes(), 0U);
}

TEST(BusOffPolicy, OffAtOnceAndOnlyBackAfterStableTime) {
  BusOffPolicy p(BusOffPolicyConfig{.stable_s = 1.0, .max_episodes = 3, .window_s = 60.0});
  EXPECT_FALSE(p.step(false, 0.0));
  EXPECT_TRUE(p.step(true, 0.01));  // the same tick
  EXPECT_TRUE(p.step(true, 0.5));
  // The controller is back at 0.51: still off for the supervisor for stable_s after 0.5.
  EXPECT_TRUE(p.step(false, 0.51));
  EXPECT_TRUE(p.step(false, 1.49));
  EXPECT_FALSE(p.step(false, 1.5));
  EXPECT_EQ(p.episodes(), 1U);
  EXPECT_FALSE(p.flapping());
}

TEST(BusOffPolicy, ABlipDuringTheStableTimeStartsItAgain) {
  BusOffPolicy p(BusOffPolicyConfig{.stable_s = 1.0, .max_episodes = 3, .window_s = 60.0});
  EXPECT_TRUE(p.step(true, 0.0));
  EXPECT_TRUE(p.step(false, 0.1));
  EXPECT_TRUE(p.step(true, 0.8));
  EXPECT_TRUE(p.step(false, 0.9));
  EXPECT_TRUE(p.step(false, 1.7));
  EXPECT_FALSE(p.step(false, 1.8));
  EXPECT_EQ(p.episodes(), 2U);
}

TEST(BusOffPolicy, FlappingBusIsHeldOffForTheWindow) {
  BusOffPolicy p(BusOffPolicyConfig{.stable_s = 1.0, .max_episodes = 3, .window_s = 60.0});
  for (int i = 0; i < 2; ++i) {
    const double t = 10.0 * i;
    EXPECT_TRUE(p.step(true, t));
    EXPECT_FALSE(p.step(false, t + 2.0));  // each recovers after stable_s
  }
  EXPECT_FALSE(p.flapping());
  EXPECT_TRUE(p.step(true, 20.0));  // the third within 60 s
  EXPECT_TRUE(p.flapping());
  EXPECT_TRUE(p.step(false, 20.1));
  EXPECT_TRUE(p.step(false, 79.99));  // held for window_s after it was last off
  EXPECT_FALSE(p.step(false, 80.0));
  EXPECT_FALSE(p.flapping());
  EXPECT_EQ(p.episodes(), 3U);
  // Later, a single episode is a glitch again.
  EXPECT_TRUE(p.step(true, 200.0));
  EXPECT_FALSE(p.flapping());
  EXPECT_FALSE(p.step(false, 201.1));
}

TEST(BusOffPolicy, EpisodesOutsideTheWindowDoNotCount) {
  BusOffPolicy p(BusOffPolicyConfig{.stable_s = 0.5, .max_episodes = 3, .window_s = 10.0});
  for (int i = 0; i < 10; ++i) {
    const double t = 11.0 * i;  // one every 11 s: never three in 10 s
    EXPECT_TRUE(p.step(true, t));
    EXPECT_FALSE(p.step(false, t + 0.6));
    EXPECT_FALSE(p.flapping());
  }
  EXPECT_EQ(p.episodes(), 10U);  // the history ring wrapped; counting is still right
}

TEST(BusOffPolicy, MaxEpisodesIsClampedToTheHistory) {
  BusOffPolicy one(BusOffPolicyConfig{.stable_s = 1.0, .max_episodes = 0, .window_s = 5.0});
  EXPECT_TRUE(one.step(true, 0.0));
  EXPECT_TRUE(one.flapping());  // 0 means 1: every episode holds for the window
  EXPECT_TRUE(one.step(false, 4.9));
  EXPECT_FALSE(one.step(false, 5.0));
  BusOffPolicy many(BusOffPolicyConfig{.stable_s = 0.1, .max_episodes = 100, .window_s = 100.0});
  for (std::uint32_t i = 0; i + 1 < kBusOffHistory; ++i) {
    EXPECT_TRUE(many.step(true, i));
    EXPECT_FALSE(many.step(false, i + 0.5));
  }
  EXPECT_FALSE(many.flapping());
  EXPECT_TRUE(many.step(true, 10.0));
  EXPECT_TRUE(many.flapping());  // 100 means kBusOffHistory
}

}  // namespace
}  // namespace forklift::vehicle
