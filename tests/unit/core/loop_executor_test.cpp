#include "core/loop_executor.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <array>
#include <atomic>
#include <cmath>
#include <new>
#include <numeric>
#include <stdexcept>
#include <thread>

namespace forklift::core {
namespace {

void* volatile g_loop_sink = nullptr;

LoopConfig at_rate(double hz, std::uint32_t warmup = 10) {
  LoopConfig config;
  config.rate_hz = hz;
  config.warmup_cycles = warmup;
  return config;
}

TEST(NextDeadline, OnTimeAdvancesOnePeriod) {
  const NextDeadline n = next_deadline(1000, 1500, 1000);
  EXPECT_EQ(n.deadline_ns, 2000);
  EXPECT_EQ(n.skipped, 0u);
}

TEST(NextDeadline, EndingExactlyOnTheNextDeadlineIsNotAnOverrun) {
  const NextDeadline n = next_deadline(1000, 2000, 1000);
  EXPECT_EQ(n.deadline_ns, 2000);
  EXPECT_EQ(n.skipped, 0u);
}

TEST(NextDeadline, OverrunSkipsWholePeriodsToTheFirstDeadlineNotInThePast) {
  NextDeadline n = next_deadline(1000, 2001, 1000);
  EXPECT_EQ(n.deadline_ns, 3000);
  EXPECT_EQ(n.skipped, 1u);
  n = next_deadline(1000, 3000, 1000);
  EXPECT_EQ(n.deadline_ns, 3000);
  EXPECT_EQ(n.skipped, 1u);
  n = next_deadline(1000, 3001, 1000);
  EXPECT_EQ(n.deadline_ns, 4000);
  EXPECT_EQ(n.skipped, 2u);
  n = next_deadline(1000, 10500, 1000);  // 8.5 periods late: 9 skipped, phase kept
  EXPECT_EQ(n.deadline_ns, 11000);
  EXPECT_EQ(n.skipped, 9u);
}

TEST(NextDeadline, KeepsPhaseOverLargeTimes) {
  const std::int64_t period = 2'000'000;  // 500 Hz
  const std::int64_t start = 1'234'567'890'123;
  const NextDeadline n = next_deadline(start, start + 7 * period + 1, period);
  EXPECT_EQ(n.skipped, 7u);
  EXPECT_EQ(n.deadline_ns, start + 8 * period);
  EXPECT_EQ((n.deadline_ns - start) % period, 0);
}

TEST(FirstDeadline, IsTheFirstGridPointAtLeastOnePeriodAhead) {
  const std::int64_t period = 10'000'000;  // 100 Hz
  // Phase 0: whole multiples of the period.
  EXPECT_EQ(first_deadline(1'234'567'890, period, 0), 1'250'000'000);
  EXPECT_EQ(first_deadline(1'240'000'000, period, 0), 1'250'000'000);  // exactly one period
  EXPECT_EQ(first_deadline(1'240'000'001, period, 0), 1'260'000'000);
  // A phase, also given as more than a period or negative (taken modulo the period).
  EXPECT_EQ(first_deadline(1'234'567'890, period, 2'500'000), 1'252'500'000);
  EXPECT_EQ(first_deadline(1'234'567'890, period, 12'500'000), 1'252'500'000);
  EXPECT_EQ(first_deadline(1'234'567'890, period, -7'500'000), 1'252'500'000);
  EXPECT_EQ(first_deadline(-15'000'000, period, 0), 0);  // floor division below zero
  for (std::int64_t now = 0; now < 3 * period; now += 777'777) {
    const std::int64_t d = first_deadline(now, period, 1'000);
    EXPECT_EQ((d - 1'000) % period, 0) << now;
    EXPECT_GE(d, now + period) << now;
    EXPECT_LT(d, now + 2 * period) << now;
  }
}

TEST(PeriodForRate, RoundsToNanosecondsAndRejectsBadRates) {
  EXPECT_EQ(period_ns_for(100.0), 10'000'000);
  EXPECT_EQ(period_ns_for(3.0), 333'333'333);
  EXPECT_THROW((void)period_ns_for(0.0), std::invalid_argument);
  EXPECT_THROW((void)period_ns_for(-5.0), std::invalid_argument);
  EXPECT_THROW((void)period_ns_for(std::nan("")), std::invalid_argument);
  EXPECT_THROW((void)period_ns_for(2e6), std::invalid_argument);  // 0.5 us period
  EXPECT_THROW(LoopExecutor(at_rate(0.0)), std::invalid_argument);
  LoopConfig bad_phase = at_rate(100.0);
  bad_phase.phase_s = std::nan("");
  EXPECT_THROW(LoopExecutor{bad_phase}, std::invalid_argument);
}

std::uint64_t total(const std::array<std::uint64_t, LatencyHistogram::kBucketCount>& h) {
  return std::accumulate(h.begin(), h.end(), std::uint64_t{0});
}

struct Recorded {
  std::array<Tick, 400> ticks{};
  std::uint64_t n = 0;
};

TEST(LoopExecutor, RunsCyclesWithConsistentStatisticsAndNoAllocation) {
  constexpr std::uint64_t kCycles = 300;
  LoopConfig config;
  config.rate_hz = 500.0;
  config.warmup_cycles = 10;
  LoopExecutor loop(config);
  Recorded rec;  // preallocated: the step itself must not allocate
  LoopExecutor* self = &loop;
  const RtReport report = loop.start([&rec, self](const Tick& tick) {
    rec.ticks[rec.n++] = tick;
    if (tick.cycle + 1 == kCycles) self->request_stop();
  });
  EXPECT_FALSE(report.fifo_requested);
  EXPECT_FALSE(report.affinity_requested);
  EXPECT_FALSE(report.lock_requested);
  loop.join();
  EXPECT_FALSE(loop.running());

  const LoopStatsSnapshot s = loop.final_stats();
  EXPECT_EQ(s.cycles, kCycles);
  EXPECT_EQ(loop.heartbeat(), kCycles);
  EXPECT_EQ(rec.n, kCycles);
  EXPECT_DOUBLE_EQ(s.period_us, 2000.0);
  EXPECT_EQ(s.loop_heap_allocations, 0u);
  EXPECT_EQ(s.wake_lateness_us.count, kCycles - 10);
  EXPECT_EQ(s.exec_us.count, kCycles - 10);
  EXPECT_EQ(total(s.lateness_histogram), kCycles - 10);
  EXPECT_EQ(total(s.exec_histogram), kCycles - 10);
  EXPECT_GE(s.wake_lateness_us.min, 0.0);  // never woken before the deadline
  EXPECT_LE(s.wake_lateness_us.min, s.wake_lateness_us.p50);
  EXPECT_LE(s.wake_lateness_us.p50, s.wake_lateness_us.p99);
  EXPECT_LE(s.wake_lateness_us.p99, s.wake_lateness_us.max);
  EXPECT_LE(s.overruns, s.skipped_cycles);

  // Ticks: consecutive cycle numbers, deadlines on the period grid, skips only as counted.
  std::uint64_t skipped = 0;
  std::uint64_t overrun_cycles = 0;
  for (std::uint64_t i = 0; i < kCycles; ++i) {
    const Tick& t = rec.ticks[i];
    EXPECT_EQ(t.cycle, i);
    EXPECT_GE(t.wake_s, t.deadline_s);
    // Phase 0: every deadline is a whole multiple of the 2 ms period of CLOCK_MONOTONIC.
    EXPECT_NEAR(std::remainder(t.deadline_s, 2e-3), 0.0, 1e-6) << i;
    if (i == 0) continue;
    const double periods = (t.deadline_s - rec.ticks[i - 1].deadline_s) / 2e-3;
    const double whole = std::round(periods);
    EXPECT_NEAR(periods, whole, 1e-3) << i;
    EXPECT_GE(whole, 1.0) << i;
    if (i > 10) {  // the gap after a measured cycle
      skipped += static_cast<std::uint64_t>(whole) - 1;
      overrun_cycles += whole > 1.0 ? 1 : 0;
    }
  }
  // The last cycle's skip (if any) is counted but has no tick after it.
  EXPECT_LE(skipped, s.skipped_cycles);
  EXPECT_LE(overrun_cycles, s.overruns);
  EXPECT_LE(s.overruns, overrun_cycles + 1);
}

TEST(LoopExecutor, NamesItsThreadWithAtMost15Characters) {
  LoopConfig config = at_rate(1000.0, 0);
  config.name = "fl-a-very-long-loop-name";
  LoopExecutor loop(config);
  std::array<char, 16> name{};
  LoopExecutor* self = &loop;
  (void)loop.start([&name, self](const Tick&) {
    (void)pthread_getname_np(pthread_self(), name.data(), name.size());
    self->request_stop();
  });
  loop.join();
  EXPECT_STREQ(name.data(), "fl-a-very-long-");
}

TEST(LoopExecutor, CountsExactlyOneAllocationPerAllocatingCycle) {
  constexpr std::uint64_t kCycles = 200;
  LoopConfig config;
  config.rate_hz = 500.0;
  config.warmup_cycles = 10;
  LoopExecutor loop(config);
  LoopExecutor* self = &loop;
  loop.start([self](const Tick& tick) {
    // Warm-up cycles allocate too (not counted); measured ones allocate every fourth cycle.
    if (tick.cycle < 10 || tick.cycle % 4 == 0) {
      g_loop_sink = ::operator new(32);
      ::operator delete(g_loop_sink);
    }
    if (tick.cycle + 1 == kCycles) self->request_stop();
  });
  loop.join();
  std::uint64_t expected = 0;
  for (std::uint64_t c = 10; c < kCycles; ++c) expected += c % 4 == 0 ? 1 : 0;
  EXPECT_EQ(expected, 47u);
  EXPECT_EQ(loop.final_stats().loop_heap_allocations, expected);
  EXPECT_EQ(loop.final_stats().cycles, kCycles);
}

TEST(LoopExecutor, PublishesLiveSnapshotsAndStopsFromOutside) {
  LoopConfig config;
  config.rate_hz = 1000.0;
  config.warmup_cycles = 5;
  LoopExecutor loop(config);
  loop.start([](const Tick&) {});
  EXPECT_TRUE(loop.running());
  std::uint64_t last_cycles = 0;
  bool went_backwards = false;
  while (loop.heartbeat() < 50) {
    const LoopStatsSnapshot s = loop.stats();
    if (s.cycles < last_cycles) went_backwards = true;
    last_cycles = s.cycles;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const LoopStatsSnapshot live = loop.stats();
  EXPECT_FALSE(went_backwards);
  EXPECT_GE(live.cycles, 50u);
  EXPECT_LE(live.cycles, loop.heartbeat());
  EXPECT_EQ(live.wake_lateness_us.count, live.cycles - 5);
  loop.request_stop();
  loop.join();
  EXPECT_FALSE(loop.running());
  const LoopStatsSnapshot end = loop.final_stats();
  EXPECT_GE(end.cycles, live.cycles);
  EXPECT_EQ(end.cycles, loop.heartbeat());
  EXPECT_EQ(end.loop_heap_allocations, 0u);
}

TEST(LoopExecutor, StartTwiceOrWithoutStepThrows) {
  LoopExecutor a(LoopConfig{});
  EXPECT_THROW(a.start(LoopExecutor::Step{}), std::invalid_argument);
  LoopExecutor b(LoopConfig{});
  b.start([&b](const Tick&) { b.request_stop(); });
  EXPECT_THROW(b.start([](const Tick&) {}), std::logic_error);
  b.join();
  EXPECT_EQ(b.final_stats().cycles, 1u);
}

TEST(LoopExecutor, DestructorStopsARunningLoop) {
  std::atomic<std::uint64_t> steps{0};
  {
    LoopExecutor loop(at_rate(1000.0));
    loop.start([&steps](const Tick&) { steps.fetch_add(1); });
    while (steps.load() < 3) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // Destroyed: the loop thread is gone, so its step runs no more (at 1 kHz, 50 ms would be ~50).
  const std::uint64_t at_exit = steps.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(steps.load(), at_exit);
}

TEST(LoopExecutor, AppliesAffinityOnTheLoopThreadAndReportsIt) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  int cpu = -1;
  for (int c = 0; c < CPU_SETSIZE && cpu < 0; ++c) {
    if (CPU_ISSET(static_cast<std::size_t>(c), &set)) cpu = c;
  }
  ASSERT_GE(cpu, 0);
  LoopConfig config;
  config.rt.cpu_affinity = {cpu};
  LoopExecutor loop(config);
  int seen_cpu = -1;
  const RtReport report = loop.start([&](const Tick&) {
    seen_cpu = sched_getcpu();
    loop.request_stop();
  });
  loop.join();
  EXPECT_TRUE(report.affinity_requested);
  EXPECT_TRUE(report.affinity_obtained) << report.detail;
  EXPECT_EQ(report.cpus, std::vector<int>{cpu});
  EXPECT_EQ(seen_cpu, cpu);
  // The caller's own affinity is untouched: only the loop thread was pinned.
  cpu_set_t after;
  CPU_ZERO(&after);
  ASSERT_EQ(sched_getaffinity(0, sizeof(after), &after), 0);
  EXPECT_TRUE(CPU_EQUAL(&set, &after));
}

}  // namespace
}  // namespace forklift::core
