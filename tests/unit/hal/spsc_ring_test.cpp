#include "hal/utility/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>
#include <thread>

namespace forklift::hal {
namespace {

TEST(SpscRing, StartsEmpty) {
  SpscRing<int, 4> ring;
  int out = -1;
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.size(), 0u);
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(out, -1);
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_FALSE(ring.try_pop().has_value());
  EXPECT_EQ(ring.capacity(), 4u);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(SpscRing, FillsToCapacityThenDropsAndCounts) {
  SpscRing<int, 4> ring;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i)) << i;
  EXPECT_EQ(ring.size(), 4u);
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_FALSE(ring.try_push(100));
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(ring.size(), 4u);
  // The refused values never entered: the contents are still 0..3 in order.
  for (int i = 0; i < 4; ++i) {
    int out = -1;
    ASSERT_TRUE(ring.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_TRUE(ring.empty());
  EXPECT_TRUE(ring.try_push(7));  // room again after pops
  EXPECT_EQ(ring.dropped(), 2u);
}

TEST(SpscRing, FifoOrderAndFrontPeeksWithoutRemoving) {
  SpscRing<int, 8> ring;
  ASSERT_TRUE(ring.try_push(10));
  ASSERT_TRUE(ring.try_push(20));
  const int* first = ring.front();
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(*first, 10);
  EXPECT_EQ(ring.front(), first);  // peeking again: same element, nothing consumed
  EXPECT_EQ(ring.size(), 2u);
  EXPECT_EQ(ring.try_pop().value(), 10);
  const int* second = ring.front();
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(*second, 20);
  EXPECT_EQ(ring.try_pop().value(), 20);
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint32_t, 8> ring;
  std::uint32_t next_in = 0;
  std::uint32_t next_out = 0;
  // Varying batch sizes so head and tail cross the end of the storage at every offset.
  for (int round = 0; round < 10000; ++round) {
    const int batch = 1 + round % 8;
    for (int i = 0; i < batch; ++i) ASSERT_TRUE(ring.try_push(next_in++));
    ASSERT_EQ(ring.size(), static_cast<std::size_t>(batch));
    for (int i = 0; i < batch; ++i) {
      std::uint32_t out = 0;
      ASSERT_TRUE(ring.try_pop(out));
      ASSERT_EQ(out, next_out++);
    }
  }
  EXPECT_EQ(next_in, next_out);
  EXPECT_GT(next_in, 8u * 1000u);
  EXPECT_EQ(ring.dropped(), 0u);
}

TEST(SpscRing, MovesNonTrivialElements) {
  SpscRing<std::unique_ptr<std::string>, 2> ring;
  EXPECT_TRUE(ring.try_push(std::make_unique<std::string>("a")));
  EXPECT_TRUE(ring.try_push(std::make_unique<std::string>("b")));
  auto c = std::make_unique<std::string>("c");
  EXPECT_FALSE(ring.try_push(std::move(c)));
  std::unique_ptr<std::string> out;
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(*out, "a");
  ASSERT_TRUE(ring.try_pop(out));
  EXPECT_EQ(*out, "b");
}

// One producer, one consumer, millions of items: every value arrives once, in order. Under TSan
// this also checks that the slot hand-over is properly ordered.
TEST(SpscRingStress, TwoThreadsNoLossNoDuplication) {
#if defined(__SANITIZE_THREAD__)
  constexpr std::uint64_t kItems = 300'000;
#else
  constexpr std::uint64_t kItems = 3'000'000;
#endif
  struct Item {
    std::uint64_t seq;
    std::uint64_t check;  // a second word, to catch a half-written slot
  };
  auto ring_owner = std::make_unique<SpscRing<Item, 256>>();  // over-aligned: aligned new
  auto& ring = *ring_owner;
  std::thread producer([&ring] {
    for (std::uint64_t i = 0; i < kItems;) {
      if (ring.try_push(Item{i, ~i})) {
        ++i;
      } else {
        std::this_thread::yield();  // two CPUs shared with builds: let the consumer run
      }
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t errors = 0;
  while (expected < kItems) {
    Item item{};
    if (!ring.try_pop(item)) {
      std::this_thread::yield();
      continue;
    }
    if (item.seq != expected || item.check != ~expected) ++errors;
    expected = item.seq + 1;
  }
  producer.join();
  EXPECT_EQ(errors, 0u);
  EXPECT_EQ(expected, kItems);
  EXPECT_TRUE(ring.empty());
}

}  // namespace
}  // namespace forklift::hal
