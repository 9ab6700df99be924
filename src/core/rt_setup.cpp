#include "core/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

namespace forklift::core {
namespace {

std::string errno_text(int err) {
  return std::string(strerrorname_np(err) != nullptr ? strerrorname_np(err) : "E?") + ": " +
         std::system_category().message(err);
}

void apply_fifo(int priority, RtReport& report) {
  report.fifo_requested = true;
  const int lo = sched_get_priority_min(SCHED_FIFO);
  const int hi = sched_get_priority_max(SCHED_FIFO);
  if (priority < lo || priority > hi) {
    report.detail += "SCHED_FIFO " + std::to_string(priority) + ": refused, priority outside [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]\n";
    return;
  }
  sched_param param{};
  param.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (err != 0) {
    report.detail += "SCHED_FIFO " + std::to_string(priority) + ": failed (" + errno_text(err) +
                     "); check LimitRTPRIO / CAP_SYS_NICE\n";
  } else {
    report.detail += "SCHED_FIFO " + std::to_string(priority) + ": ok\n";
  }
}

void apply_affinity(const std::vector<int>& cpus, RtReport& report) {
  report.affinity_requested = true;
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE) {
      report.detail += "affinity: refused, CPU " + std::to_string(cpu) + " out of range\n";
      return;
    }
    CPU_SET(static_cast<std::size_t>(cpu), &set);
  }
  const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (err != 0) {
    report.detail += "affinity: failed (" + errno_text(err) + ")\n";
    return;
  }
  // The kernel silently narrows a mask to the cpuset, so compare what we got with what we asked.
  std::vector<int> wanted = cpus;
  std::sort(wanted.begin(), wanted.end());
  wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
  report.affinity_obtained = current_affinity() == wanted;
  report.detail +=
      report.affinity_obtained ? "affinity: ok\n" : "affinity: narrowed by the cpuset\n";
}

void apply_lock(RtReport& report) {
  report.lock_requested = true;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int err = errno;
    report.detail += "mlockall: failed (" + errno_text(err) + "); check LimitMEMLOCK\n";
    return;
  }
  report.memory_locked = true;
  report.detail += "mlockall: ok\n";
}

}  // namespace

bool preempt_rt_kernel() {
  std::ifstream in("/sys/kernel/realtime");
  int value = 0;
  return in && (in >> value) && value == 1;
}

void prefault_stack(std::size_t bytes) noexcept {
  // One fixed chunk per recursion level keeps it standard C++ (no VLA or alloca). volatile stops
  // the compiler from dropping the writes, and the read after the call keeps every frame alive
  // (no tail call reusing one frame), so the whole depth is touched.
  constexpr std::size_t kChunk = 16 * 1024;
  volatile unsigned char chunk[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) chunk[i] = 0;
  chunk[kChunk - 1] = 0;
  if (bytes > kChunk) prefault_stack(bytes - kChunk);
  chunk[0] = chunk[kChunk - 1];
}

std::vector<int> current_affinity() {
  std::vector<int> cpus;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(static_cast<std::size_t>(cpu), &set)) cpus.push_back(cpu);
  }
  return cpus;
}

RtReport apply_rt(const RtRequest& request) {
  RtReport report;
  // Lock first so the stack pages touched next stay resident.
  if (request.lock_memory) apply_lock(report);
  if (request.stack_prefault_bytes > 0) prefault_stack(request.stack_prefault_bytes);
  if (!request.cpu_affinity.empty()) apply_affinity(request.cpu_affinity, report);
  if (request.realtime_priority != 0) apply_fifo(request.realtime_priority, report);

  int policy = SCHED_OTHER;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) == 0) {
    report.fifo_obtained = policy == SCHED_FIFO;
    report.priority = param.sched_priority;
  }
  report.cpus = current_affinity();
  report.preempt_rt = preempt_rt_kernel();
  report.detail += std::string("kernel: ") + (report.preempt_rt ? "PREEMPT_RT" : "not PREEMPT_RT");
  return report;
}

}  // namespace forklift::core
