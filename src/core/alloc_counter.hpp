#pragma once
// Counts heap allocations made through operator new on threads that opted in, so the daemon can
// prove that its loop thread does not allocate after start-up.
//
// alloc_counter.cpp replaces the global operator new / new[] / delete / delete[] (plain, sized,
// aligned and nothrow forms) with versions that forward to malloc / aligned_alloc / free and, when
// the calling thread's flag is on, bump a thread-local and a process-wide counter. Only operator
// new is counted: direct malloc() calls (C libraries, strdup, ...) are not. The replacement lives
// in the same object file as the functions below, so any program that calls one of them (the loop
// executor does) links the replacement in; it coexists with ASan and TSan, which still see the
// underlying malloc/free.
#include <cstdint>

namespace forklift::core::alloc_counter {

// Turn counting on or off for the calling thread (off by default on every thread).
void set_counting(bool on) noexcept;
[[nodiscard]] bool counting() noexcept;

// Allocations made by all threads while their flag was on, since process start.
[[nodiscard]] std::uint64_t count() noexcept;

// Allocations made by the calling thread while its flag was on, since the thread started.
[[nodiscard]] std::uint64_t thread_count() noexcept;

// RAII: counting on for the calling thread while in scope, restoring the previous state.
class ScopedCounting {
 public:
  ScopedCounting() noexcept : previous_(counting()) { set_counting(true); }
  ~ScopedCounting() { set_counting(previous_); }
  ScopedCounting(const ScopedCounting&) = delete;
  ScopedCounting& operator=(const ScopedCounting&) = delete;

 private:
  bool previous_;
};

}  // namespace forklift::core::alloc_counter
