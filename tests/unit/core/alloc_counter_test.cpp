#include "core/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <new>
#include <thread>

namespace forklift::core {
namespace {

// Storing every pointer here makes it escape, so the compiler cannot elide a new/delete pair.
void* volatile g_sink = nullptr;

struct alignas(256) OverAligned {
  unsigned char bytes[256];
};

TEST(AllocCounter, OffByDefaultOnEveryThread) {
  bool on = true;
  std::uint64_t counted = 1;
  std::thread t([&] {
    on = alloc_counter::counting();
    g_sink = new int(1);
    delete static_cast<int*>(g_sink);
    counted = alloc_counter::thread_count();
  });
  t.join();
  EXPECT_FALSE(on);
  EXPECT_EQ(counted, 0u);
}

TEST(AllocCounter, CountsEveryOperatorNewFormWhileOn) {
  std::uint64_t thread_delta = 0;
  std::uint64_t global_delta = 0;
  bool aligned_ok = false;
  bool was_on = false;
  bool non_null = false;
  std::thread t([&] {
    const std::uint64_t global_before = alloc_counter::count();
    alloc_counter::set_counting(true);
    was_on = alloc_counter::counting();
    g_sink = new int(1);
    delete static_cast<int*>(g_sink);
    g_sink = new int[8];
    delete[] static_cast<int*>(g_sink);
    g_sink = new (std::nothrow) int(2);
    delete static_cast<int*>(g_sink);
    auto* aligned = new OverAligned;
    g_sink = aligned;
    aligned_ok = reinterpret_cast<std::uintptr_t>(aligned) % 256 == 0;
    delete aligned;
    g_sink = new OverAligned[3];
    delete[] static_cast<OverAligned*>(g_sink);
    g_sink = ::operator new(0);  // zero bytes still gives a unique non-null pointer
    non_null = g_sink != nullptr;
    ::operator delete(g_sink);
    alloc_counter::set_counting(false);
    g_sink = new int(3);  // off again: not counted
    delete static_cast<int*>(g_sink);
    thread_delta = alloc_counter::thread_count();
    global_delta = alloc_counter::count() - global_before;
  });
  t.join();
  EXPECT_EQ(thread_delta, 6u);
  EXPECT_EQ(global_delta, 6u);
  EXPECT_TRUE(aligned_ok);
  EXPECT_TRUE(was_on);
  EXPECT_TRUE(non_null);
}

TEST(AllocCounter, OtherThreadsAllocationsAreNotCounted) {
  const std::uint64_t before = alloc_counter::count();
  std::thread counted([] {
    alloc_counter::ScopedCounting on;
    for (int i = 0; i < 3; ++i) {
      g_sink = new int(i);
      delete static_cast<int*>(g_sink);
    }
  });
  counted.join();
  // This thread has counting off: its allocations do not move the global counter.
  for (int i = 0; i < 5; ++i) {
    g_sink = new int(i);
    delete static_cast<int*>(g_sink);
  }
  EXPECT_EQ(alloc_counter::count() - before, 3u);
}

TEST(AllocCounter, ScopedCountingRestoresPreviousState) {
  EXPECT_FALSE(alloc_counter::counting());
  {
    alloc_counter::ScopedCounting outer;
    EXPECT_TRUE(alloc_counter::counting());
    {
      alloc_counter::ScopedCounting inner;
      EXPECT_TRUE(alloc_counter::counting());
    }
    EXPECT_TRUE(alloc_counter::counting());
  }
  EXPECT_FALSE(alloc_counter::counting());
}

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
// Sanitizer allocators abort on impossible sizes instead of returning null, so only without them.
TEST(AllocCounter, FailedAllocationThrowsOrReturnsNull) {
  const std::size_t huge = std::numeric_limits<std::size_t>::max() / 2;
  EXPECT_THROW(g_sink = ::operator new(huge), std::bad_alloc);
  EXPECT_EQ(::operator new(huge, std::nothrow), nullptr);
  EXPECT_EQ(::operator new (huge, std::align_val_t{64}, std::nothrow), nullptr);
  EXPECT_THROW(
      g_sink = ::operator new (std::numeric_limits<std::size_t>::max(), std::align_val_t{64}),
      std::bad_alloc);
}
#endif

}  // namespace
}  // namespace forklift::core
