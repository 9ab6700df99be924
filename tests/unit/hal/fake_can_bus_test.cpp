#include "hal/fake/fake_can_bus.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <thread>
#include <vector>

#include "hal/fake/virtual_clock.hpp"

namespace forklift::hal {
namespace {

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

std::optional<CanEvent> next(CanBus& bus) {
  auto r = bus.receive();
  EXPECT_TRUE(r.ok());
  return r.ok() ? *r : std::nullopt;
}

std::vector<CanFrame> drain_frames(CanBus& bus) {
  std::vector<CanFrame> out;
  while (auto ev = next(bus)) {
    if (ev->type == CanEvent::Type::kFrame) out.push_back(ev->frame);
  }
  return out;
}

class FakeCanBusTest : public ::testing::Test {
 protected:
  VirtualClock clock{100.0};
  FakeCanBus bus{clock, FakeCanBusOptions{.max_endpoints = 3, .seed = 1}};
};

TEST_F(FakeCanBusTest, DeliversToEveryOtherEndpointNotToSelf) {
  auto daemon = bus.connect("daemon");
  auto truck = bus.connect("truck");
  auto monitor = bus.connect("monitor");
  ASSERT_TRUE(daemon && truck && monitor);
  EXPECT_EQ(bus.connect("one too many"), nullptr);
  EXPECT_EQ(bus.index_of("truck"), 1U);
  EXPECT_EQ(bus.index_of("nobody"), std::nullopt);

  ASSERT_TRUE(daemon->send(frame(0x101, {1, 2, 3})).ok());
  for (CanBus* rx : {truck.get(), monitor.get()}) {
    auto ev = next(*rx);
    ASSERT_TRUE(ev);
    ASSERT_EQ(ev->type, CanEvent::Type::kFrame);
    EXPECT_EQ(ev->frame.id, 0x101U);
    EXPECT_EQ(ev->frame.len, 3);
    EXPECT_EQ(ev->frame.data[2], 3);
    EXPECT_EQ(ev->frame.stamp_s, 100.0);
    EXPECT_FALSE(next(*rx));
  }
  EXPECT_FALSE(next(*daemon));
  EXPECT_EQ(daemon->stats().tx_frames, 1U);
  EXPECT_EQ(truck->stats().rx_frames, 1U);
  EXPECT_EQ(bus.endpoint(2).stats().rx_frames, 1U);
}

TEST_F(FakeCanBusTest, ReceiveMergesSendersInDeliveryOrder) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  auto& c = bus.endpoint(2);
  bus.set_delay(0, 0.010);
  ASSERT_TRUE(a.send(frame(0x1, {})).ok());  // visible at 100.010
  clock.advance(0.002);
  ASSERT_TRUE(b.send(frame(0x2, {})).ok());  // visible at 100.002
  ASSERT_TRUE(b.send(frame(0x3, {})).ok());  // same time, sent later
  clock.advance(0.010);
  auto frames = drain_frames(c);
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[0].id, 0x2U);
  EXPECT_EQ(frames[1].id, 0x3U);
  EXPECT_EQ(frames[2].id, 0x1U);
  EXPECT_DOUBLE_EQ(frames[2].stamp_s, 100.010);
}

TEST_F(FakeCanBusTest, FiltersPassOnlyMatchingIds) {
  auto& tx = bus.endpoint(0);
  auto& rx = bus.endpoint(1);
  const std::array<CanFilter, 2> filters{CanFilter{0x100, 0x7F0}, CanFilter{0x200, 0x7FF}};
  ASSERT_TRUE(rx.set_filters(filters).ok());
  for (std::uint32_t id : {0x100U, 0x10FU, 0x110U, 0x200U, 0x201U})
    ASSERT_TRUE(tx.send(frame(id, {0})).ok());
  auto frames = drain_frames(rx);
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[0].id, 0x100U);
  EXPECT_EQ(frames[1].id, 0x10FU);
  EXPECT_EQ(frames[2].id, 0x200U);
  EXPECT_EQ(drain_frames(bus.endpoint(2)).size(), 5U) << "filters are per endpoint";

  ASSERT_TRUE(rx.set_filters({}).ok());
  ASSERT_TRUE(tx.send(frame(0x7FF, {})).ok());
  EXPECT_EQ(drain_frames(rx).size(), 1U);
  std::array<CanFilter, FakeCanBus::kMaxFilters + 1> too_many{};
  EXPECT_EQ(rx.set_filters(too_many).error().code, ErrorCode::kInvalidArgument);
}

TEST_F(FakeCanBusTest, DropAllCutsTheStreamOfOneSender) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  auto& c = bus.endpoint(2);
  bus.set_drop_probability(0, 1.0);
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(a.send(frame(0x10, {1})).ok()) << "the sender is not told";
  ASSERT_TRUE(b.send(frame(0x20, {2})).ok());
  EXPECT_TRUE(drain_frames(b).empty());
  auto frames = drain_frames(c);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].id, 0x20U);
  EXPECT_EQ(bus.fault_counters(0).dropped, 10U);
  EXPECT_EQ(a.stats().tx_frames, 10U);
  bus.set_drop_probability(0, 0.0);
  ASSERT_TRUE(a.send(frame(0x10, {1})).ok());
  EXPECT_EQ(drain_frames(b).size(), 1U);
}

// Which of 200 frames get through with drop probability p on a bus seeded with `seed`.
std::vector<std::uint32_t> survivors(std::uint64_t seed, double p, std::size_t endpoint) {
  VirtualClock clock;
  FakeCanBus bus(clock, {.max_endpoints = 2, .seed = seed});
  bus.set_drop_probability(endpoint, p);
  std::vector<std::uint32_t> ids;
  for (std::uint32_t i = 0; i < 200; ++i) {
    EXPECT_TRUE(bus.endpoint(0).send(frame(i, {})).ok());
    for (const auto& f : drain_frames(bus.endpoint(1))) ids.push_back(f.id);
  }
  return ids;
}

TEST(FakeCanBusDeterminism, DropProbabilityIsReproducibleFromTheSeed) {
  const auto first = survivors(7, 0.3, 0);
  EXPECT_EQ(survivors(7, 0.3, 0), first);
  EXPECT_EQ(survivors(7, 0.3, FakeCanBus::kBusWide), first) << "one draw per frame either way";
  EXPECT_NE(survivors(8, 0.3, 0), first);
  // 200 Bernoulli(0.7) trials: 140 expected, outside 110..170 is a > 5 sigma event.
  EXPECT_GT(first.size(), 110U);
  EXPECT_LT(first.size(), 170U);
}

TEST_F(FakeCanBusTest, DelayIsHonouredAgainstTheVirtualClock) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  bus.set_delay(FakeCanBus::kBusWide, 0.020);
  bus.set_delay(0, 0.005);  // adds to the bus-wide delay
  ASSERT_TRUE(a.send(frame(0x42, {9})).ok());
  EXPECT_FALSE(next(b));
  clock.advance(0.024);
  EXPECT_FALSE(next(b));
  clock.advance(0.001);
  auto ev = next(b);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->frame.id, 0x42U);
  EXPECT_DOUBLE_EQ(ev->frame.stamp_s, 100.025);
}

TEST_F(FakeCanBusTest, CorruptChangesExactlyOneByte) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  bus.set_corrupt_probability(0, 1.0);
  const CanFrame sent = frame(0x300, {10, 20, 30, 40, 50, 60, 70, 80});
  std::array<int, 8> changed_at{};
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(a.send(sent).ok());
    auto ev = next(b);
    ASSERT_TRUE(ev);
    EXPECT_EQ(ev->frame.id, sent.id);
    EXPECT_EQ(ev->frame.len, sent.len);
    int differing = 0;
    for (std::size_t k = 0; k < 8; ++k) {
      if (ev->frame.data[k] != sent.data[k]) {
        ++differing;
        ++changed_at[k];
      }
    }
    EXPECT_EQ(differing, 1);
  }
  EXPECT_EQ(bus.fault_counters(0).corrupted, 50U);
  int positions_hit = 0;
  for (int n : changed_at) positions_hit += n > 0 ? 1 : 0;
  EXPECT_GT(positions_hit, 1) << "the corrupted byte is drawn, not always the same one";
}

TEST_F(FakeCanBusTest, BusOffFailsSendsAndRestartIsReported) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  bus.set_bus_off(0, true);
  auto r = a.send(frame(0x1, {}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kBusOff);
  EXPECT_TRUE(a.stats().bus_off);
  EXPECT_EQ(a.stats().tx_dropped, 1U);

  ASSERT_TRUE(b.send(frame(0x2, {})).ok());
  auto ev = next(a);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kError);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kBusOff);
  EXPECT_EQ(ev->error.stamp_s, 100.0);
  EXPECT_FALSE(next(a)) << "a bus-off controller receives nothing";
  EXPECT_FALSE(next(b)) << "b's own frame does not come back";

  clock.advance(0.1);
  bus.set_bus_off(0, false);
  ev = next(a);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kError);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kRestarted);
  EXPECT_DOUBLE_EQ(ev->error.stamp_s, 100.1);
  EXPECT_FALSE(a.stats().bus_off);
  EXPECT_EQ(a.stats().error_events, 2U);
  ASSERT_TRUE(a.send(frame(0x3, {})).ok());
  EXPECT_EQ(drain_frames(b).size(), 1U);
}

TEST_F(FakeCanBusTest, InjectedControllerErrorsArriveOnceAndFramesKeepFlowing) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  bus.inject_error(0, CanErrorKind::kControllerProblem);
  bus.inject_error(0, CanErrorKind::kTxTimeout);
  bus.inject_error(0, CanErrorKind::kBusOff);      // only through set_bus_off
  bus.inject_error(0, CanErrorKind::kRxOverflow);  // only by overflowing a ring
  ASSERT_TRUE(b.send(frame(0x2, {})).ok());
  auto ev = next(a);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kError);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kControllerProblem);
  ev = next(a);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kTxTimeout);
  ev = next(a);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->type, CanEvent::Type::kFrame);  // an error-passive controller still receives
  EXPECT_EQ(ev->frame.id, 0x2U);
  EXPECT_FALSE(next(a));
  EXPECT_FALSE(a.stats().bus_off);
  EXPECT_EQ(a.stats().error_events, 2U);
  EXPECT_FALSE(next(b)) << "injected on endpoint 0 only";
}

TEST_F(FakeCanBusTest, BusWideBusOffReachesEveryEndpoint) {
  bus.set_bus_off(FakeCanBus::kBusWide, true);
  for (std::size_t i = 0; i < bus.endpoint_count(); ++i) {
    EXPECT_EQ(bus.endpoint(i).send(frame(0x1, {})).error().code, ErrorCode::kBusOff);
    auto ev = next(bus.endpoint(i));
    ASSERT_TRUE(ev);
    EXPECT_EQ(ev->error.kind, CanErrorKind::kBusOff);
  }
  bus.clear_faults();
  for (std::size_t i = 0; i < bus.endpoint_count(); ++i) {
    auto ev = next(bus.endpoint(i));
    ASSERT_TRUE(ev);
    EXPECT_EQ(ev->error.kind, CanErrorKind::kRestarted);
  }
}

TEST_F(FakeCanBusTest, StuckSenderRepeatsItsLastFrame) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  ASSERT_TRUE(a.send(frame(0x200, {1, 0})).ok());
  bus.set_stuck(0, true);
  ASSERT_TRUE(a.send(frame(0x200, {2, 1})).ok());
  ASSERT_TRUE(a.send(frame(0x201, {3, 2})).ok());
  bus.set_stuck(0, false);
  ASSERT_TRUE(a.send(frame(0x200, {4, 3})).ok());
  auto frames = drain_frames(b);
  ASSERT_EQ(frames.size(), 4U);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(frames[i].id, 0x200U);
    EXPECT_EQ(frames[i].data[0], 1);
    EXPECT_EQ(frames[i].data[1], 0);
  }
  EXPECT_EQ(frames[3].data[0], 4);
  EXPECT_EQ(bus.fault_counters(0).repeated, 2U);
}

TEST_F(FakeCanBusTest, FullRingCountsRxDropsAndReportsOverflow) {
  auto& a = bus.endpoint(0);
  auto& b = bus.endpoint(1);
  const std::size_t extra = 5;
  for (std::size_t i = 0; i < FakeCanBus::kRingCapacity + extra; ++i)
    ASSERT_TRUE(a.send(frame(0x5, {})).ok());
  EXPECT_EQ(b.stats().rx_dropped, extra);
  auto ev = next(b);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kError);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kRxOverflow);
  EXPECT_EQ(drain_frames(b).size(), FakeCanBus::kRingCapacity);
  EXPECT_EQ(b.stats().rx_frames, FakeCanBus::kRingCapacity);
}

TEST_F(FakeCanBusTest, RejectsOverlongFrames) {
  CanFrame f = frame(0x1, {});
  f.len = 9;
  EXPECT_EQ(bus.endpoint(0).send(f).error().code, ErrorCode::kInvalidArgument);
}

TEST(FakeCanBusStress, ThreeThreadsExchangeFramesWhileTheDelayChanges) {
  MonotonicClock clock;
  FakeCanBus bus(clock, {.max_endpoints = 3, .seed = 3});
  constexpr std::uint32_t kFrames = 20000;
  std::atomic<bool> go{false};
  std::array<std::atomic<std::uint64_t>, 3> received{};
  std::array<std::atomic<bool>, 3> order_ok{};
  auto node = [&](std::size_t self) {
    CanBus& ep = bus.endpoint(self);
    std::array<std::uint32_t, 3> last_seq{};
    bool ok_order = true;
    std::uint64_t got = 0;
    while (!go.load()) std::this_thread::yield();
    std::uint32_t sent = 0;
    // Keep receiving until the other two have finished sending and the rings are empty.
    for (int idle = 0; idle < 2000;) {
      if (sent < kFrames) {
        CanFrame f;
        f.id = static_cast<std::uint32_t>(self);
        f.len = 4;
        std::memcpy(f.data.data(), &sent, 4);
        if (ep.send(f).ok()) ++sent;
      }
      auto ev = ep.receive();
      if (ev.ok() && *ev && (*ev)->type == CanEvent::Type::kFrame) {
        std::uint32_t seq = 0;
        std::memcpy(&seq, (*ev)->frame.data.data(), 4);
        const std::uint32_t from = (*ev)->frame.id;
        if (last_seq[from] != 0 && seq <= last_seq[from]) ok_order = false;
        last_seq[from] = seq;
        ++got;
        idle = 0;
      } else if (sent >= kFrames) {
        ++idle;
        std::this_thread::yield();
      }
    }
    received[self] = got;
    order_ok[self] = ok_order;
  };
  std::thread t0(node, 0), t1(node, 1), t2(node, 2);
  go = true;
  std::thread faults([&] {
    for (int i = 0; i < 50; ++i) {
      bus.set_delay(FakeCanBus::kBusWide, i % 2 == 0 ? 50e-6 : 0.0);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    bus.set_delay(FakeCanBus::kBusWide, 0.0);
  });
  t0.join();
  t1.join();
  t2.join();
  faults.join();
  // The threads are gone: what is still in flight may now be read from here.
  std::this_thread::sleep_for(std::chrono::milliseconds(1));
  for (std::size_t i = 0; i < 3; ++i) received[i] += drain_frames(bus.endpoint(i)).size();
  for (std::size_t i = 0; i < 3; ++i) {
    const CanBusStats s = bus.endpoint(i).stats();
    EXPECT_EQ(s.tx_frames, kFrames);
    EXPECT_EQ(received[i].load() + s.rx_dropped, 2U * kFrames)
        << "every frame arrived or was counted";
    EXPECT_EQ(s.rx_frames, received[i].load());
    EXPECT_TRUE(order_ok[i].load()) << "frames from one sender keep their order";
  }
}

}  // namespace
}  // namespace forklift::hal
