#include "core/loop_executor.hpp"

#include <pthread.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <future>
#include <stdexcept>
#include <utility>

#include "core/alloc_counter.hpp"

namespace forklift::core {
namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

double to_s(std::int64_t ns) noexcept {
  return static_cast<double>(ns) * 1e-9;
}
double to_us(std::int64_t ns) noexcept {
  return static_cast<double>(ns) * 1e-3;
}

std::int64_t phase_ns_for(double phase_s, std::int64_t period_ns) {
  if (!std::isfinite(phase_s)) throw std::invalid_argument("loop phase must be a finite time");
  // fmod first: the product stays small whatever the phase.
  return std::llround(std::fmod(phase_s, static_cast<double>(period_ns) * 1e-9) * 1e9);
}

void sleep_until(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // clock_nanosleep returns the error instead of setting errno; a signal only interrupts the
  // sleep, the absolute deadline stays the same.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

NextDeadline next_deadline(std::int64_t deadline_ns, std::int64_t now_ns,
                           std::int64_t period_ns) noexcept {
  const std::int64_t next = deadline_ns + period_ns;
  if (now_ns <= next || period_ns <= 0) return {next, 0};
  const std::int64_t late = now_ns - next;
  const std::int64_t skipped = (late + period_ns - 1) / period_ns;
  return {next + skipped * period_ns, static_cast<std::uint64_t>(skipped)};
}

std::int64_t first_deadline(std::int64_t now_ns, std::int64_t period_ns,
                            std::int64_t phase_ns) noexcept {
  const std::int64_t phase = ((phase_ns % period_ns) + period_ns) % period_ns;
  const std::int64_t earliest = now_ns + period_ns;
  // The grid point at or below `earliest` (floor division, also for negative times), then up.
  std::int64_t k = (earliest - phase) / period_ns;
  if (k * period_ns + phase > earliest) --k;
  const std::int64_t below = k * period_ns + phase;
  return below == earliest ? below : below + period_ns;
}

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

std::int64_t period_ns_for(double rate_hz) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw std::invalid_argument("loop rate must be a finite number of Hz above 0");
  }
  const double period = 1e9 / rate_hz;
  if (period < 1e3 || period > 3600e9) {
    throw std::invalid_argument("loop period must be between 1 us and 1 hour");
  }
  return std::llround(period);
}

LoopExecutor::LoopExecutor(LoopConfig config)
    : config_(std::move(config)),
      period_ns_(period_ns_for(config_.rate_hz)),
      phase_ns_(phase_ns_for(config_.phase_s, period_ns_)) {}

LoopExecutor::~LoopExecutor() {
  request_stop();
  join();
}

RtReport LoopExecutor::start(Step step) {
  if (started_) throw std::logic_error("LoopExecutor::start called twice");
  if (!step) throw std::invalid_argument("LoopExecutor::start needs a step function");
  started_ = true;
  step_ = std::move(step);
  running_.store(true, std::memory_order_release);
  // The thread owns the promise, so set_value never races with its destruction here.
  std::promise<RtReport> ready;
  std::future<RtReport> report = ready.get_future();
  try {
    thread_ = std::thread([this, ready = std::move(ready)]() mutable {
      // Named for top -H, ps -L, perf and ftrace (16 bytes with the terminating NUL).
      if (!config_.name.empty()) {
        (void)pthread_setname_np(pthread_self(), config_.name.substr(0, 15).c_str());
      }
      ready.set_value(apply_rt(config_.rt));
      loop();
    });
  } catch (...) {
    running_.store(false, std::memory_order_release);
    throw;
  }
  return report.get();
}

void LoopExecutor::request_stop() noexcept {
  stop_.store(true, std::memory_order_release);
}

void LoopExecutor::join() {
  if (thread_.joinable()) thread_.join();
}

bool LoopExecutor::running() const noexcept {
  return running_.load(std::memory_order_acquire);
}

std::uint64_t LoopExecutor::heartbeat() const noexcept {
  return heartbeat_.load(std::memory_order_relaxed);
}

LoopStatsSnapshot LoopExecutor::stats() {
  return published_.read();
}

LoopStatsSnapshot LoopExecutor::final_stats() const {
  return final_;
}

void LoopExecutor::loop() noexcept {
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
  static_assert(std::atomic<bool>::is_always_lock_free);

  LatencyStats lateness;
  LatencyStats exec;
  std::uint64_t cycle = 0;
  std::uint64_t overruns = 0;
  std::uint64_t skipped_cycles = 0;
  std::uint64_t alloc_base = 0;
  bool measuring = false;

  auto begin_measuring = [&]() noexcept {
    measuring = true;
    alloc_base = alloc_counter::thread_count();
    alloc_counter::set_counting(true);
  };
  auto fill = [&](LoopStatsSnapshot& s) noexcept {
    s.cycles = cycle;
    s.overruns = overruns;
    s.skipped_cycles = skipped_cycles;
    s.loop_heap_allocations = measuring ? alloc_counter::thread_count() - alloc_base : 0;
    s.period_us = to_us(period_ns_);
    s.wake_lateness_us = lateness.summary();
    s.exec_us = exec.summary();
    s.lateness_histogram = lateness.histogram().buckets();
    s.exec_histogram = exec.histogram().buckets();
  };

  if (config_.warmup_cycles == 0) begin_measuring();
  std::int64_t deadline = first_deadline(monotonic_ns(), period_ns_, phase_ns_);
  while (!stop_.load(std::memory_order_acquire)) {
    sleep_until(deadline);
    const std::int64_t wake = monotonic_ns();
    step_(Tick{cycle, to_s(deadline), to_s(wake)});
    const std::int64_t end = monotonic_ns();

    const NextDeadline next = next_deadline(deadline, end, period_ns_);
    if (measuring) {
      lateness.add(to_us(wake - deadline));
      exec.add(to_us(end - wake));
      if (next.skipped > 0) {
        ++overruns;
        skipped_cycles += next.skipped;
      }
    }
    deadline = next.deadline_ns;
    ++cycle;
    if (!measuring && cycle >= config_.warmup_cycles) begin_measuring();

    fill(published_.back());
    published_.publish();
    heartbeat_.fetch_add(1, std::memory_order_relaxed);
  }
  fill(final_);
  alloc_counter::set_counting(false);
  running_.store(false, std::memory_order_release);
}

}  // namespace forklift::core
