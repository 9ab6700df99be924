#include <gtest/gtest.h>

#include "vehicle/codec.hpp"

namespace forklift::vehicle {
namespace {

TEST(RollingCounter, CountsZeroToFifteenAndWraps) {
  RollingCounter counter;
  for (int lap = 0; lap < 3; ++lap) {
    for (std::uint8_t expected = 0; expected < 16; ++expected) {
      EXPECT_EQ(counter.peek(), expected);
      EXPECT_EQ(counter.next(), expected);
    }
  }
}

TEST(CounterCheck, AcceptsTheNextCounterIncludingTheWrap) {
  CounterCheck check;
  EXPECT_EQ(check.check(13), CounterVerdict::kFirst);
  EXPECT_EQ(check.check(14), CounterVerdict::kNext);
  EXPECT_EQ(check.check(15), CounterVerdict::kNext);
  EXPECT_EQ(check.check(0), CounterVerdict::kNext);  // 15 -> 0
  EXPECT_EQ(check.check(1), CounterVerdict::kNext);
  EXPECT_EQ(check.lost_frames(), 0U);
  EXPECT_EQ(check.accepted_frames(), 5U);
}

TEST(CounterCheck, RejectsARepeatedCounterAndKeepsItsPlace) {
  CounterCheck check;
  EXPECT_EQ(check.check(4), CounterVerdict::kFirst);
  EXPECT_EQ(check.check(4), CounterVerdict::kRepeated);
  EXPECT_FALSE(accepted(CounterVerdict::kRepeated));
  EXPECT_EQ(check.check(4), CounterVerdict::kRepeated);
  EXPECT_EQ(check.check(5), CounterVerdict::kNext);  // the repeat did not move the expectation
  EXPECT_EQ(check.repeats(), 2U);
  EXPECT_EQ(check.accepted_frames(), 2U);
}

TEST(CounterCheck, CountsJumpsAsLostFrames) {
  CounterCheck check;
  EXPECT_EQ(check.check(3), CounterVerdict::kFirst);
  EXPECT_EQ(check.check(7), CounterVerdict::kJump);  // 4, 5, 6 lost
  EXPECT_TRUE(accepted(CounterVerdict::kJump));
  EXPECT_EQ(check.lost_frames(), 3U);
  EXPECT_EQ(check.check(8), CounterVerdict::kNext);
  EXPECT_EQ(check.check(2), CounterVerdict::kJump);  // across the wrap: 9..15, 0, 1 = 9 lost
  EXPECT_EQ(check.lost_frames(), 12U);
  EXPECT_EQ(check.check(1), CounterVerdict::kJump);  // one behind = 15 ahead: 14 lost
  EXPECT_EQ(check.lost_frames(), 26U);
}

TEST(CounterCheck, UsesLowFourBitsAndResets) {
  CounterCheck check;
  EXPECT_EQ(check.check(0x1F), CounterVerdict::kFirst);
  EXPECT_EQ(check.check(0x00), CounterVerdict::kNext);
  check.reset();
  EXPECT_EQ(check.check(0), CounterVerdict::kFirst);
  EXPECT_EQ(check.accepted_frames(), 1U);
}

TEST(CounterTracker, TracksEachIdSeparately) {
  CounterTracker tracker;
  EXPECT_EQ(tracker.check(SteeringCommand::kId, 0), CounterVerdict::kFirst);
  EXPECT_EQ(tracker.check(DriveCommand::kId, 0), CounterVerdict::kFirst);
  EXPECT_EQ(tracker.check(SteeringCommand::kId, 1), CounterVerdict::kNext);
  EXPECT_EQ(tracker.check(DriveCommand::kId, 0), CounterVerdict::kRepeated);
  EXPECT_EQ(tracker.check(SystemState::kId, 9), CounterVerdict::kFirst);
  EXPECT_EQ(tracker.check(SystemState::kId, 12), CounterVerdict::kJump);
  ASSERT_NE(tracker.find(SystemState::kId), nullptr);
  EXPECT_EQ(tracker.find(SystemState::kId)->lost_frames(), 2U);
  EXPECT_EQ(tracker.find(DriveCommand::kId)->repeats(), 1U);
  EXPECT_EQ(tracker.find(0x7FF), nullptr);
  EXPECT_EQ(tracker.check(0x7FF, 3), CounterVerdict::kFirst);
  EXPECT_EQ(tracker.check(0x7FF, 3), CounterVerdict::kFirst);  // unknown ids are not tracked
  tracker.reset();
  EXPECT_EQ(tracker.check(DriveCommand::kId, 0), CounterVerdict::kFirst);
}

TEST(CounterTracker, SeesTheCounterTheCodecSent) {
  RollingCounter tx;
  CounterTracker rx;
  MastReport m;
  for (int i = 0; i < 40; ++i) {
    const hal::CanFrame frame = encode(m, tx.next());
    Result<Message> decoded = decode(frame);
    ASSERT_TRUE(decoded.ok());
    const CounterVerdict v = rx.check(frame.id, message_counter(*decoded));
    const CounterVerdict expected = i == 0    ? CounterVerdict::kFirst
                                    : i == 21 ? CounterVerdict::kJump
                                              : CounterVerdict::kNext;
    EXPECT_EQ(v, expected) << i;
    if (i == 20) {
      tx.next();  // two frames lost on the bus
      tx.next();
    }
  }
  EXPECT_EQ(rx.find(MastReport::kId)->lost_frames(), 2U);
  EXPECT_EQ(rx.find(MastReport::kId)->accepted_frames(), 40U);
}

}  // namespace
}  // namespace forklift::vehicle
