#pragma once
// Real-time settings for the calling thread: SCHED_FIFO priority, CPU affinity, locked memory and a
// prefaulted stack. Each step reports what it actually obtained; a refusal (no CAP_SYS_NICE, no
// RLIMIT_MEMLOCK, a CPU outside the cpuset) is reported, never fatal, so the daemon also runs
// unprivileged on a development machine.
#include <cstddef>
#include <string>
#include <vector>

namespace forklift::core {

struct RtRequest {
  int realtime_priority = 0;                      // SCHED_FIFO priority (1..99); 0 = don't ask
  std::vector<int> cpu_affinity;                  // CPUs to pin the thread to; empty = don't ask
  bool lock_memory = false;                       // mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t stack_prefault_bytes = 256 * 1024;  // stack touched once so the loop never faults
};

struct RtReport {
  bool fifo_requested = false;
  bool fifo_obtained = false;  // the thread's policy is SCHED_FIFO after the attempt
  int priority = 0;            // the thread's priority as read back
  bool affinity_requested = false;
  bool affinity_obtained = false;
  std::vector<int> cpus;  // the thread's affinity as read back
  bool lock_requested = false;
  bool memory_locked = false;
  bool preempt_rt = false;  // /sys/kernel/realtime reads 1
  std::string detail;       // one line per step, with errno reasons
};

// Applies the request to the calling thread and reads back what it got. Allocates (the report's
// strings and vectors): call it at thread start, before the allocation-free part begins.
RtReport apply_rt(const RtRequest& request);

// True when the running kernel is PREEMPT_RT (/sys/kernel/realtime contains "1").
bool preempt_rt_kernel();

// Touches `bytes` of the calling thread's stack so those pages are mapped (and, with mlockall,
// locked) before the loop starts.
void prefault_stack(std::size_t bytes) noexcept;

// The calling thread's CPU affinity, ascending.
std::vector<int> current_affinity();

}  // namespace forklift::core
