#include "core/rt_setup.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <fstream>
#include <thread>

namespace forklift::core {
namespace {

// Every case runs on a fresh thread so the test process itself keeps its scheduling.
RtReport apply_on_new_thread(const RtRequest& request) {
  RtReport report;
  std::thread t([&] { report = apply_rt(request); });
  t.join();
  return report;
}

TEST(RtSetup, EmptyRequestChangesNothingAndReadsBackState) {
  const RtReport r = apply_on_new_thread(RtRequest{});
  EXPECT_FALSE(r.fifo_requested);
  EXPECT_FALSE(r.fifo_obtained);
  EXPECT_FALSE(r.affinity_requested);
  EXPECT_FALSE(r.affinity_obtained);
  EXPECT_FALSE(r.lock_requested);
  EXPECT_FALSE(r.memory_locked);
  EXPECT_EQ(r.cpus, current_affinity());
  EXPECT_FALSE(r.cpus.empty());
  EXPECT_NE(r.detail.find("kernel: "), std::string::npos);
}

TEST(RtSetup, OutOfRangePriorityIsRefusedWithReason) {
  RtRequest request;
  request.realtime_priority = 1000;
  const RtReport r = apply_on_new_thread(request);
  EXPECT_TRUE(r.fifo_requested);
  EXPECT_FALSE(r.fifo_obtained);
  EXPECT_NE(r.detail.find("SCHED_FIFO 1000: refused, priority outside [1, 99]"), std::string::npos)
      << r.detail;
}

TEST(RtSetup, FifoReportMatchesWhatTheThreadGot) {
  // Depending on privileges this is granted or refused (EPERM); either way the report must say
  // exactly what the thread ended up with.
  RtRequest request;
  request.realtime_priority = 1;
  int policy = -1;
  int priority = -1;
  RtReport r;
  std::thread t([&] {
    r = apply_rt(request);
    sched_param param{};
    pthread_getschedparam(pthread_self(), &policy, &param);
    priority = param.sched_priority;
  });
  t.join();
  EXPECT_TRUE(r.fifo_requested);
  EXPECT_EQ(r.fifo_obtained, policy == SCHED_FIFO);
  EXPECT_EQ(r.priority, priority);
  if (r.fifo_obtained) {
    EXPECT_EQ(r.priority, 1);
    EXPECT_NE(r.detail.find("SCHED_FIFO 1: ok"), std::string::npos) << r.detail;
  } else {
    EXPECT_NE(r.detail.find("SCHED_FIFO 1: failed (EPERM"), std::string::npos) << r.detail;
  }
}

TEST(RtSetup, InvalidCpusAreReportedNotFatal) {
  RtRequest request;
  request.cpu_affinity = {-1};
  RtReport r = apply_on_new_thread(request);
  EXPECT_TRUE(r.affinity_requested);
  EXPECT_FALSE(r.affinity_obtained);
  EXPECT_NE(r.detail.find("CPU -1 out of range"), std::string::npos) << r.detail;

  request.cpu_affinity = {1000};  // inside cpu_set_t, but no such CPU here
  r = apply_on_new_thread(request);
  EXPECT_FALSE(r.affinity_obtained);
  EXPECT_NE(r.detail.find("affinity: failed (EINVAL"), std::string::npos) << r.detail;
  EXPECT_EQ(r.cpus, current_affinity());  // unchanged
}

TEST(RtSetup, DuplicateCpusStillCountAsObtained) {
  const std::vector<int> mine = current_affinity();
  ASSERT_FALSE(mine.empty());
  RtRequest request;
  request.cpu_affinity = {mine.front(), mine.front()};
  const RtReport r = apply_on_new_thread(request);
  EXPECT_TRUE(r.affinity_obtained) << r.detail;
  EXPECT_EQ(r.cpus, std::vector<int>{mine.front()});
}

TEST(RtSetup, PreemptRtDetectionFollowsSysfs) {
  std::ifstream in("/sys/kernel/realtime");
  int value = 0;
  const bool expected = in && (in >> value) && value == 1;
  EXPECT_EQ(preempt_rt_kernel(), expected);
  EXPECT_EQ(apply_on_new_thread(RtRequest{}).preempt_rt, expected);
}

}  // namespace
}  // namespace forklift::core
