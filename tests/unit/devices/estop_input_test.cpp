#include "estop/estop_input.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estop/safety_outputs.hpp"
#include "hal/fake/fake_gpio_chip.hpp"
#include "hal/fake/virtual_clock.hpp"

namespace forklift::estop {
namespace {

TEST(EstopDebouncer, StartsPressedAndReleasesOnlyAfterTheHoldTime) {
  EstopDebouncer d(DebounceConfig{0.0, 0.05});
  EXPECT_TRUE(d.pressed());
  EXPECT_TRUE(std::isnan(d.changed_at_s()));
  EXPECT_TRUE(d.step(false, 1.00));
  EXPECT_TRUE(d.step(false, 1.04));
  EXPECT_FALSE(d.step(false, 1.05));
  EXPECT_DOUBLE_EQ(d.changed_at_s(), 1.05);
}

TEST(EstopDebouncer, BounceWhileReleasingRestartsTheHold) {
  EstopDebouncer d(DebounceConfig{0.0, 0.05});
  EXPECT_TRUE(d.step(false, 0.00));
  EXPECT_TRUE(d.step(false, 0.03));
  // A bounce back to open must not be forgotten: the hold starts again from the next close.
  EXPECT_TRUE(d.step(true, 0.04));
  EXPECT_TRUE(d.step(false, 0.05));
  EXPECT_TRUE(d.step(false, 0.09));
  EXPECT_FALSE(d.step(false, 0.10));
}

TEST(EstopDebouncer, PressIsImmediateByDefault) {
  EstopDebouncer d(DebounceConfig{0.0, 0.05});
  d.step(false, 0.0);
  ASSERT_FALSE(d.step(false, 0.1));
  EXPECT_TRUE(d.step(true, 0.11));
  EXPECT_DOUBLE_EQ(d.changed_at_s(), 0.11);
}

TEST(EstopDebouncer, PressHoldFiltersGlitchesShorterThanIt) {
  EstopDebouncer d(DebounceConfig{0.01, 0.0});
  EXPECT_FALSE(d.step(false, 0.0));
  EXPECT_FALSE(d.step(true, 0.100));
  EXPECT_FALSE(d.step(false, 0.105));  // 5 ms glitch: ignored
  EXPECT_FALSE(d.step(true, 0.200));
  EXPECT_FALSE(d.step(true, 0.205));
  EXPECT_TRUE(d.step(true, 0.215));
}

class EstopInputTest : public ::testing::Test {
 protected:
  hal::FakeGpioChip chip{4};
  hal::VirtualClock clock{100.0};
  static constexpr double kTick = 0.01;

  const EstopStatus& tick(EstopInput& in) { return in.update(clock.advance(kTick)); }
};

TEST_F(EstopInputTest, ClosedChainReleasesAfterDebounceThenOpenChainPressesOnNextSample) {
  EstopInput in(chip, EstopConfig{2, ChainPolarity::kClosedReadsHigh, {0.0, 0.05}});
  EXPECT_TRUE(in.status().pressed);
  chip.set_input(2, true);  // chain closed
  int ticks = 0;
  while (tick(in).pressed) ++ticks;
  // Samples at +10 ms ... the first one starts the hold, released 50 ms later.
  EXPECT_EQ(ticks, 5);
  EXPECT_FALSE(in.status().raw_pressed);
  EXPECT_EQ(in.status().presses, 0u);

  chip.set_input(2, false);  // somebody hits the button
  const EstopStatus& s = tick(in);
  EXPECT_TRUE(s.pressed);
  EXPECT_DOUBLE_EQ(s.changed_at_s, clock.now());
  EXPECT_EQ(s.presses, 1u);
}

TEST_F(EstopInputTest, PulseBetweenTwoSamplesIsAPress) {
  EstopInput in(chip, EstopConfig{2, ChainPolarity::kClosedReadsHigh, {0.0, 0.05}});
  chip.set_input(2, true);
  while (tick(in).pressed) {
  }
  // Open and closed again within one sample period: the line reads closed at the next sample.
  chip.set_input(2, false);
  chip.set_input(2, true);
  const EstopStatus& s = tick(in);
  EXPECT_TRUE(s.raw_pressed);
  EXPECT_TRUE(s.pressed);
  EXPECT_EQ(s.presses, 1u);
  EXPECT_EQ(s.pulses, 1u);
  // A plain release is one edge and is not a pulse; the release hold then runs as usual.
  int ticks = 0;
  while (tick(in).pressed) ++ticks;
  EXPECT_EQ(ticks, 5);
  EXPECT_EQ(in.status().pulses, 1u);
  chip.set_input(2, false);
  EXPECT_TRUE(tick(in).pressed);
  chip.set_input(2, true);  // one edge: released, hold starts
  EXPECT_TRUE(tick(in).pressed);
  EXPECT_EQ(in.status().pulses, 1u);
  EXPECT_FALSE(in.status().raw_pressed);
}

TEST(FakeGpioChipEdges, CountsChangesOfAnInputOnly) {
  hal::FakeGpioChip chip(2);
  chip.set_input(0, false);  // no change from the initial low: no edge
  EXPECT_EQ(chip.take_edges(0).value(), 0u);
  chip.set_input(0, true);
  chip.set_input(0, false);
  chip.set_input(0, true);
  EXPECT_EQ(chip.take_edges(0).value(), 3u);
  EXPECT_EQ(chip.take_edges(0).value(), 0u);  // taken
  EXPECT_EQ(chip.take_edges(1).value(), 0u);
  EXPECT_FALSE(chip.take_edges(5).ok());
}

TEST_F(EstopInputTest, InvertedPolarity) {
  EstopInput in(chip, EstopConfig{0, ChainPolarity::kClosedReadsLow, {0.0, 0.0}});
  chip.set_input(0, false);
  EXPECT_FALSE(tick(in).pressed);
  chip.set_input(0, true);
  EXPECT_TRUE(tick(in).pressed);
}

TEST_F(EstopInputTest, ReadErrorIsPressedAndCounted) {
  // Index 7 is out of range on a 4-line chip: every read fails, as an unplugged chip would.
  EstopInput broken(chip, EstopConfig{7, ChainPolarity::kClosedReadsHigh, {0.0, 0.0}});
  for (int i = 0; i < 3; ++i) {
    const EstopStatus& s = tick(broken);
    EXPECT_TRUE(s.pressed);
    EXPECT_TRUE(s.raw_pressed);
    EXPECT_TRUE(s.read_failed);
  }
  EXPECT_EQ(broken.status().read_errors, 3u);
}

TEST_F(EstopInputTest, StuckClosedContactKeepsReadingReleased) {
  // The fake's stuck fault models a welded contact: the input cannot see a press. This is why the
  // chain has two channels in hardware; here it documents that the driver reports what it reads.
  EstopInput in(chip, EstopConfig{1, ChainPolarity::kClosedReadsHigh, {0.0, 0.0}});
  chip.set_stuck(1, true);
  chip.set_input(1, false);
  EXPECT_FALSE(tick(in).pressed);
  chip.set_stuck(1, std::nullopt);
  EXPECT_TRUE(tick(in).pressed);
}

TEST(OutputLine, WritesOnlyOnChange) {
  hal::FakeGpioChip chip(2);
  OutputLine beacon(chip, 1);
  ASSERT_TRUE(beacon.set(false).ok());  // first call always writes: the level is unknown
  EXPECT_EQ(chip.write_count(1), 1u);
  ASSERT_TRUE(beacon.set(false).ok());
  EXPECT_EQ(chip.write_count(1), 1u);
  ASSERT_TRUE(beacon.set(true).ok());
  ASSERT_TRUE(beacon.set(true).ok());
  EXPECT_EQ(chip.write_count(1), 2u);
  EXPECT_TRUE(chip.output(1));
  EXPECT_TRUE(beacon.on());
}

TEST(OutputLine, WriteErrorIsReturnedAndCounted) {
  hal::FakeGpioChip chip(1);
  OutputLine horn(chip, 3);
  auto r = horn.set(true);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_FALSE(horn.set(true).ok());  // retried, not cached
  EXPECT_EQ(horn.write_errors(), 2u);
}

TEST(EnableRelay, LevelModeHoldsWhileEnabledAndDropsAtOnce) {
  hal::FakeGpioChip chip(1);
  {
    EnableRelay relay(chip, 0, RelayMode::kLevel);
    ASSERT_TRUE(relay.update(true).ok());
    ASSERT_TRUE(relay.update(true).ok());
    EXPECT_TRUE(chip.output(0));
    EXPECT_EQ(chip.write_count(0), 1u);
    ASSERT_TRUE(relay.update(false).ok());
    EXPECT_FALSE(chip.output(0));
    ASSERT_TRUE(relay.update(true).ok());
    EXPECT_TRUE(chip.output(0));
  }
  // Destroyed while enabled: the line is driven low on the way out.
  EXPECT_FALSE(chip.output(0));
}

TEST(EnableRelay, PulsedModeTogglesEveryTickWhileEnabledAndHoldsLowOtherwise) {
  hal::FakeGpioChip chip(1);
  EnableRelay relay(chip, 0, RelayMode::kPulsed);
  bool expected = false;
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(relay.update(true).ok());
    expected = !expected;
    EXPECT_EQ(chip.output(0), expected) << i;
  }
  EXPECT_EQ(chip.write_count(0), 6u);
  ASSERT_TRUE(relay.update(false).ok());
  EXPECT_FALSE(chip.output(0));
  const std::size_t writes = chip.write_count(0);
  ASSERT_TRUE(relay.update(false).ok());
  ASSERT_TRUE(relay.update(false).ok());
  EXPECT_EQ(chip.write_count(0), writes);  // steady low: no edges for the watchdog module
  EXPECT_FALSE(relay.enabled());
}

TEST(SafetyGpio, RequiresEstopAndRelayAndReportsBadUrls) {
  auto none = open_safety_gpio(SafetyGpioUrls{});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(std::string_view(none.error().what), "no e-stop GPIO line");
  auto no_relay = open_safety_gpio(SafetyGpioUrls{"gpiochip0:1", "", "", ""});
  ASSERT_FALSE(no_relay.ok());
  EXPECT_EQ(std::string_view(no_relay.error().what), "no autonomy-enable relay GPIO line");
  auto bad = open_safety_gpio(SafetyGpioUrls{"gpiochip0", "gpiochip0:2", "", ""});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  auto missing = open_safety_gpio(SafetyGpioUrls{"no-such-chip-q:1", "no-such-chip-q:2", "", ""});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

}  // namespace
}  // namespace forklift::estop
