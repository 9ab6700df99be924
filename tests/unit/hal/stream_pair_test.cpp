#include "hal/fake/stream_pair.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>
#include <thread>
#include <vector>

#include "bytes_of.hpp"

namespace forklift::hal {
namespace {

using Dir = StreamPair::Direction;

using testing::bytes_of;

std::string read_all(ByteStream& s) {
  std::string out;
  std::array<std::uint8_t, 64> buf{};
  for (;;) {
    auto n = s.read(buf);
    if (!n || *n == 0) return out;
    out.append(reinterpret_cast<const char*>(buf.data()), *n);
  }
}

TEST(StreamPair, BytesFlowBothWays) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(pair.take_a(), nullptr);
  ASSERT_EQ(a->write(bytes_of("GD0000108000\n")).value(), 13U);
  EXPECT_EQ(pair.in_flight(Dir::kAtoB), 13U);
  EXPECT_TRUE(b->wait_readable(0.0).value());
  EXPECT_EQ(read_all(*b), "GD0000108000\n");
  EXPECT_FALSE(b->wait_readable(0.001).value());
  ASSERT_EQ(b->write(bytes_of("reply")).value(), 5U);
  EXPECT_EQ(read_all(*a), "reply");
  EXPECT_EQ(read_all(*a), "");
}

TEST(StreamPair, WriteStopsWhenTheRingIsFull) {
  StreamPair pair;
  auto a = pair.take_a();
  std::vector<std::uint8_t> big(StreamPair::kCapacity + 100, 0x55);
  EXPECT_EQ(a->write(big).value(), StreamPair::kCapacity);
  EXPECT_EQ(a->write(big).value(), 0U);
}

TEST(StreamPair, CloseIsSeenByThePeerAfterDraining) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  ASSERT_EQ(a->write(bytes_of("bye")).value(), 3U);
  a->close();
  EXPECT_FALSE(a->is_open());
  EXPECT_TRUE(b->is_open());
  std::array<std::uint8_t, 2> buf{};
  EXPECT_EQ(b->read(buf).value(), 2U);
  EXPECT_EQ(b->read(buf).value(), 1U);
  auto r = b->read(buf);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDisconnected);
  EXPECT_EQ(b->write(bytes_of("x")).error().code, ErrorCode::kDisconnected);
  EXPECT_EQ(a->read(buf).error().code, ErrorCode::kDisconnected);
  EXPECT_TRUE(b->wait_readable(1.0).value()) << "a dead peer is 'readable': read() says why";
}

TEST(StreamPair, DestroyingAnEndClosesIt) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  a.reset();
  std::array<std::uint8_t, 2> buf{};
  EXPECT_EQ(b->read(buf).error().code, ErrorCode::kDisconnected);
}

TEST(StreamPair, DisconnectCutsBothDirections) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  ASSERT_EQ(a->write(bytes_of("in flight")).value(), 9U);
  pair.disconnect();
  EXPECT_EQ(a->write(bytes_of("late")).error().code, ErrorCode::kDisconnected);
  EXPECT_EQ(read_all(*b), "in flight");
  std::array<std::uint8_t, 4> buf{};
  EXPECT_EQ(b->read(buf).error().code, ErrorCode::kDisconnected);
  EXPECT_EQ(a->read(buf).error().code, ErrorCode::kDisconnected);
}

TEST(StreamPair, DropNextLosesExactlyThatManyBytes) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  pair.drop_next(Dir::kAtoB, 4);
  EXPECT_EQ(a->write(bytes_of("ab")).value(), 2U);  // the writer cannot tell
  EXPECT_EQ(a->write(bytes_of("cdefgh")).value(), 6U);
  EXPECT_EQ(read_all(*b), "efgh");
  ASSERT_EQ(b->write(bytes_of("other way")).value(), 9U);
  EXPECT_EQ(read_all(*a), "other way");
}

TEST(StreamPair, CorruptNextFlipsOneByte) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  ASSERT_EQ(a->write(bytes_of("12")).value(), 2U);
  pair.corrupt_next(Dir::kAtoB);
  ASSERT_EQ(a->write(bytes_of("345")).value(), 3U);
  const std::string got = read_all(*b);
  ASSERT_EQ(got.size(), 5U);
  EXPECT_EQ(got.substr(0, 2), "12");
  EXPECT_EQ(static_cast<std::uint8_t>(got[2]), static_cast<std::uint8_t>(~'3'));
  EXPECT_EQ(got.substr(3), "45");
}

TEST(StreamPair, StallHoldsBytesUntilReleased) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  pair.set_stalled(Dir::kAtoB, true);
  ASSERT_EQ(a->write(bytes_of("held")).value(), 4U);
  EXPECT_EQ(read_all(*b), "");
  EXPECT_FALSE(b->wait_readable(0.002).value());
  ASSERT_EQ(b->write(bytes_of("free")).value(), 4U);
  EXPECT_EQ(read_all(*a), "free") << "only a -> b is stalled";
  pair.set_stalled(Dir::kAtoB, false);
  EXPECT_EQ(read_all(*b), "held");
}

TEST(StreamPair, TwoThreadTransferArrivesInOrder) {
  StreamPair pair;
  auto a = pair.take_a();
  auto b = pair.take_b();
  constexpr std::size_t kTotal = 1'000'000;
  std::thread writer([&] {
    std::array<std::uint8_t, 1000> chunk{};
    std::size_t sent = 0;
    while (sent < kTotal) {
      for (std::size_t i = 0; i < chunk.size(); ++i)
        chunk[i] = static_cast<std::uint8_t>((sent + i) % 251);
      const std::size_t want = std::min(chunk.size(), kTotal - sent);
      auto n = a->write(std::span<const std::uint8_t>(chunk.data(), want));
      ASSERT_TRUE(n.ok());
      sent += *n;
      if (*n == 0) std::this_thread::yield();
    }
    a->close();
  });
  std::size_t received = 0;
  std::size_t mismatches = 0;
  std::array<std::uint8_t, 777> buf{};
  for (;;) {
    auto ready = b->wait_readable(5.0);
    ASSERT_TRUE(ready.ok());
    ASSERT_TRUE(*ready);
    auto n = b->read(buf);
    if (!n) {
      EXPECT_EQ(n.error().code, ErrorCode::kDisconnected);
      break;
    }
    for (std::size_t i = 0; i < *n; ++i) {
      if (buf[i] != static_cast<std::uint8_t>((received + i) % 251)) ++mismatches;
    }
    received += *n;
  }
  writer.join();
  EXPECT_EQ(received, kTotal);
  EXPECT_EQ(mismatches, 0U);
}

}  // namespace
}  // namespace forklift::hal
