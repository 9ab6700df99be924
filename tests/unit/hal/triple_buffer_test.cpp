#include "hal/utility/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <memory>
#include <thread>

namespace forklift::hal {
namespace {

TEST(TripleBuffer, ReadsInitialValueUntilFirstWrite) {
  TripleBuffer<int> buffer(42);
  bool fresh = true;
  EXPECT_EQ(buffer.read(&fresh), 42);
  EXPECT_FALSE(fresh);
  EXPECT_EQ(buffer.read(&fresh), 42);
  EXPECT_FALSE(fresh);
}

TEST(TripleBuffer, DefaultConstructedHoldsValueInitialisedT) {
  TripleBuffer<double> buffer;
  EXPECT_EQ(buffer.read(), 0.0);
}

TEST(TripleBuffer, LatestWriteWinsAndFreshFlagOnlyOnce) {
  TripleBuffer<int> buffer(0);
  buffer.write(1);
  buffer.write(2);
  buffer.write(3);
  bool fresh = false;
  EXPECT_EQ(buffer.read(&fresh), 3);
  EXPECT_TRUE(fresh);
  EXPECT_EQ(buffer.read(&fresh), 3);  // no new write: same value, not fresh
  EXPECT_FALSE(fresh);
  buffer.write(4);
  EXPECT_EQ(buffer.read(&fresh), 4);
  EXPECT_TRUE(fresh);
}

TEST(TripleBuffer, InPlaceBackAndPublish) {
  TripleBuffer<std::array<int, 3>> buffer;
  auto& slot = buffer.back();
  slot = {7, 8, 9};
  buffer.publish();
  bool fresh = false;
  const auto& value = buffer.read(&fresh);
  EXPECT_TRUE(fresh);
  EXPECT_EQ(value, (std::array<int, 3>{7, 8, 9}));
}

TEST(TripleBuffer, AlternatingWritesAndReadsNeverReturnStaleValue) {
  TripleBuffer<int> buffer(-1);
  for (int i = 0; i < 1000; ++i) {
    buffer.write(i);
    if (i % 3 == 0) buffer.write(i);  // repeated publication of the same value
    bool fresh = false;
    ASSERT_EQ(buffer.read(&fresh), i);
    ASSERT_TRUE(fresh);
  }
}

// One writer publishing a struct whose every word carries the sequence number, one reader
// checking each read: never torn (all words equal), never going backwards. Under TSan this checks
// that slot ownership is handed over with the right ordering.
TEST(TripleBufferStress, ReaderNeverSeesTornOrOlderValue) {
#if defined(__SANITIZE_THREAD__)
  constexpr std::uint64_t kWrites = 200'000;
#else
  constexpr std::uint64_t kWrites = 2'000'000;
#endif
  struct Payload {
    std::array<std::uint64_t, 16> words{};
  };
  auto buffer = std::make_unique<TripleBuffer<Payload>>();
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t seq = 1; seq <= kWrites; ++seq) {
      Payload& p = buffer->back();
      for (auto& w : p.words) w = seq;
      buffer->publish();
      if (seq % 64 == 0) std::this_thread::yield();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t last = 0;
  std::uint64_t torn = 0;
  std::uint64_t backwards = 0;
  std::uint64_t fresh_reads = 0;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    bool fresh = false;
    const Payload& p = buffer->read(&fresh);
    const std::uint64_t seq = p.words[0];
    for (std::uint64_t w : p.words) torn += w != seq ? 1 : 0;
    if (seq < last) ++backwards;
    if (fresh) {
      ++fresh_reads;
      if (seq == last) ++backwards;  // fresh means a newer value than the last one read
    }
    last = seq;
    if (finished) break;  // this read came after the writer's last publish
    std::this_thread::yield();
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kWrites);  // the final read sees the final write
  EXPECT_GT(fresh_reads, 0u);
}

}  // namespace
}  // namespace forklift::hal
