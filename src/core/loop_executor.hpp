#pragma once
// The fixed-rate loop: one thread, absolute CLOCK_MONOTONIC deadlines (clock_nanosleep with
// TIMER_ABSTIME, as cyclictest does), skip-ahead by whole periods on overrun, per-cycle wake
// lateness and execution time, and a heap-allocation counter that proves the loop allocates nothing
// after warm-up. Statistics leave the loop through a TripleBuffer; the loop thread never allocates,
// locks or formats text after warm-up.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "core/loop_stats.hpp"
#include "core/rt_setup.hpp"
#include "hal/utility/triple_buffer.hpp"

namespace forklift::core {

struct LoopConfig {
  double rate_hz = 100.0;  // must be finite and > 0
  RtRequest rt;
  std::uint32_t warmup_cycles = 10;  // excluded from statistics and allocation counting
  // Deadlines fall on whole multiples of the period of CLOCK_MONOTONIC plus phase_s (taken modulo
  // the period; must be finite), so the loop has the same phase in every run: a cyclictest
  // --secaligned beside it can be put on that phase (tools/latency_check.sh, docs/latency.md), and
  // two executors in one process can be kept off each other's wake-ups.
  double phase_s = 0.0;
  // The loop thread's name (pthread_setname_np; at most 15 characters are kept; "" = inherited).
  std::string name;
};

// One cycle, as the step sees it. Times are CLOCK_MONOTONIC seconds.
struct Tick {
  std::uint64_t cycle;  // 0, 1, 2, ... (skipped periods do not get a number)
  double deadline_s;    // when this cycle was due
  double wake_s;        // when the loop thread actually woke
};

// Deadline arithmetic, pure: the deadline after `deadline` once a cycle ended at `now`. Normally
// deadline + period; when `now` is already past that (an overrun), the deadline moves ahead by
// whole periods to the first one not before `now`, and `skipped` says how many periods were
// skipped, so the loop never runs a burst of late cycles to catch up. All in nanoseconds.
struct NextDeadline {
  std::int64_t deadline_ns;
  std::uint64_t skipped;
};
[[nodiscard]] NextDeadline next_deadline(std::int64_t deadline_ns, std::int64_t now_ns,
                                         std::int64_t period_ns) noexcept;

// The first deadline of a loop started at `now`: the earliest time at least one period after
// `now` that is a whole multiple of the period plus `phase_ns` (any value; taken modulo the
// period). Pure, in nanoseconds; period_ns > 0.
[[nodiscard]] std::int64_t first_deadline(std::int64_t now_ns, std::int64_t period_ns,
                                          std::int64_t phase_ns) noexcept;

// CLOCK_MONOTONIC in nanoseconds.
[[nodiscard]] std::int64_t monotonic_ns() noexcept;

// The period for a rate, rounded to whole nanoseconds; throws std::invalid_argument unless the rate
// is finite and gives a period between 1 us and 1 hour.
[[nodiscard]] std::int64_t period_ns_for(double rate_hz);

class LoopExecutor {
 public:
  using Step = std::function<void(const Tick&)>;

  // Throws std::invalid_argument on a bad rate (see period_ns_for) or a phase that is not finite.
  explicit LoopExecutor(LoopConfig config);
  ~LoopExecutor();  // requests stop and joins
  LoopExecutor(const LoopExecutor&) = delete;
  LoopExecutor& operator=(const LoopExecutor&) = delete;

  // Spawns the loop thread, names it, applies the RT settings on it and returns the report once
  // they are applied; the first cycle is due on the first grid point (see LoopConfig::phase_s) at
  // least one period after that. Throws std::logic_error if started twice.
  RtReport start(Step step);
  // Thread-safe, also callable from inside the step: the current cycle is the last one.
  void request_stop() noexcept;
  void join();
  [[nodiscard]] bool running() const noexcept;
  // +1 per completed cycle (relaxed atomic), for a watchdog supervisor on another thread.
  [[nodiscard]] std::uint64_t heartbeat() const noexcept;
  // The latest snapshot the loop published (every cycle). Only ONE thread may call this.
  LoopStatsSnapshot stats();
  // The statistics at loop exit; valid after join().
  [[nodiscard]] LoopStatsSnapshot final_stats() const;

  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }

 private:
  void loop() noexcept;

  LoopConfig config_;
  std::int64_t period_ns_;
  std::int64_t phase_ns_;
  Step step_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> heartbeat_{0};
  hal::TripleBuffer<LoopStatsSnapshot> published_;
  LoopStatsSnapshot final_{};
  bool started_ = false;
};

}  // namespace forklift::core
