#pragma once
// The two planners behind control::PlannerPort. PlannerWorker plans on its own thread (OMPL
// allocates; the loop must not): the loop hands a request over through an atomic flag, the worker
// writes the answer into one of two preallocated plans and flags it back. InlinePlanner plans
// inside submit() and answers at the next poll(), for the campaign runner and lock-step tests,
// where determinism matters more than the loop's timing.
#include <array>
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>

#include "control/approach_planner.hpp"

namespace forklift::app {

class PlannerWorker final : public control::PlannerPort {
 public:
  PlannerWorker();
  ~PlannerWorker() override;
  PlannerWorker(const PlannerWorker&) = delete;
  PlannerWorker& operator=(const PlannerWorker&) = delete;

  bool submit(const control::ApproachRequest& request) override;
  const control::ApproachPlan* poll() override;
  bool submit_calibration(std::span<const estimation::MountObservation> observations,
                          const geometry::Mount& nominal) override;
  const estimation::MountCalibration* poll_calibration(const char*& error) override;
  [[nodiscard]] std::uint64_t plans() const { return plans_.load(std::memory_order_relaxed); }

 private:
  void run();

  // The calibration job (same hand-over protocol as the plans, its own state).
  std::span<const estimation::MountObservation> observations_;
  geometry::Mount nominal_{};
  estimation::MountCalibration calibration_{};
  const char* calibration_error_ = nullptr;
  std::atomic<int> calibration_state_{0};
  std::unique_ptr<std::array<control::ApproachPlan, 2>> plans_buffer_;
  control::ApproachRequest request_{};
  std::size_t slot_ = 0;  // where the next plan goes
  // 0 idle, 1 request waiting (loop -> worker), 2 answer ready (worker -> loop).
  std::atomic<int> state_{0};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> plans_{0};
  // The worker sleeps on this between requests; the loop only notifies (notify_one takes no lock).
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread thread_;
};

class InlinePlanner final : public control::PlannerPort {
 public:
  InlinePlanner() : plans_(std::make_unique<std::array<control::ApproachPlan, 2>>()) {}
  bool submit(const control::ApproachRequest& request) override;
  const control::ApproachPlan* poll() override;
  bool submit_calibration(std::span<const estimation::MountObservation> observations,
                          const geometry::Mount& nominal) override;
  const estimation::MountCalibration* poll_calibration(const char*& error) override;

 private:
  estimation::MountCalibration calibration_{};
  const char* calibration_error_ = nullptr;
  bool calibration_ready_ = false;
  std::unique_ptr<std::array<control::ApproachPlan, 2>> plans_;
  std::size_t slot_ = 0;
  bool ready_ = false;
};

}  // namespace forklift::app
