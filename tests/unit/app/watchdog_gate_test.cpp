#include "app/watchdog_gate.hpp"

#include <gtest/gtest.h>

namespace forklift::app {
namespace {

TEST(WatchdogGate, PingsAtHalfTheIntervalWhileTheLoopAdvances) {
  WatchdogGate gate(2.0);
  EXPECT_TRUE(gate.should_ping(10.0, 5));
  EXPECT_FALSE(gate.should_ping(10.5, 55));  // not due yet (next at 11.0)
  EXPECT_TRUE(gate.should_ping(11.0, 105));
  EXPECT_FALSE(gate.should_ping(11.9, 190));
  EXPECT_TRUE(gate.should_ping(12.1, 200));
}

TEST(WatchdogGate, AStalledLoopStopsThePings) {
  WatchdogGate gate(1.0);
  EXPECT_TRUE(gate.should_ping(0.0, 1));
  EXPECT_FALSE(gate.should_ping(0.6, 1));  // due, but the heartbeat did not move
  EXPECT_FALSE(gate.should_ping(5.0, 1));
  EXPECT_TRUE(gate.should_ping(5.1, 2));   // the loop came back
}

TEST(WatchdogGate, NoWatchdogNoPings) {
  WatchdogGate gate(0.0);
  EXPECT_FALSE(gate.should_ping(100.0, 1));
  EXPECT_FALSE(gate.should_ping(200.0, 2));
}

}  // namespace
}  // namespace forklift::app
