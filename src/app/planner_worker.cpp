#include "app/planner_worker.hpp"

namespace forklift::app {

PlannerWorker::PlannerWorker()
    : plans_buffer_(std::make_unique<std::array<control::ApproachPlan, 2>>()),
      thread_([this] { run(); }) {}

PlannerWorker::~PlannerWorker() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
  }
  wake_.notify_one();
  thread_.join();
}

bool PlannerWorker::submit(const control::ApproachRequest& request) {
  // Busy with a request, or an answer not yet taken: the worker may be reading request_.
  if (state_.load(std::memory_order_acquire) != 0) return false;
  request_ = request;
  state_.store(1, std::memory_order_release);
  // Without the mutex a wake-up can be missed; the worker then finds the request on its next
  // 50 ms timeout. The loop never blocks on the worker.
  wake_.notify_one();
  return true;
}

const control::ApproachPlan* PlannerWorker::poll() {
  if (state_.load(std::memory_order_acquire) != 2) return nullptr;
  const control::ApproachPlan* plan = &(*plans_buffer_)[slot_];
  slot_ = 1 - slot_;
  state_.store(0, std::memory_order_release);
  return plan;
}

bool PlannerWorker::submit_calibration(std::span<const estimation::MountObservation> observations,
                                       const geometry::Mount& nominal) {
  if (calibration_state_.load(std::memory_order_acquire) != 0) return false;
  observations_ = observations;
  nominal_ = nominal;
  calibration_state_.store(1, std::memory_order_release);
  wake_.notify_one();
  return true;
}

const estimation::MountCalibration* PlannerWorker::poll_calibration(const char*& error) {
  error = nullptr;
  if (calibration_state_.load(std::memory_order_acquire) != 2) return nullptr;
  calibration_state_.store(0, std::memory_order_release);
  if (calibration_error_ != nullptr) {
    error = calibration_error_;
    return nullptr;
  }
  return &calibration_;
}

namespace {

// The fit, with its failure as the error's static text.
void fit(std::span<const estimation::MountObservation> observations, const geometry::Mount& nominal,
         estimation::MountCalibration& out, const char*& error) {
  const Result<estimation::MountCalibration> r = estimation::calibrate_mount(observations, nominal);
  error = r.ok() ? nullptr : r.error().what;
  if (r.ok()) out = r.value();
}

}  // namespace

void PlannerWorker::run() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(50), [this] {
        return stop_.load() || state_.load(std::memory_order_acquire) == 1 ||
               calibration_state_.load(std::memory_order_acquire) == 1;
      });
    }
    if (stop_.load()) return;
    if (state_.load(std::memory_order_acquire) == 1) {
      control::plan_approach(request_, (*plans_buffer_)[slot_]);
      plans_.fetch_add(1, std::memory_order_relaxed);
      state_.store(2, std::memory_order_release);
    }
    if (calibration_state_.load(std::memory_order_acquire) == 1) {
      fit(observations_, nominal_, calibration_, calibration_error_);
      calibration_state_.store(2, std::memory_order_release);
    }
  }
}

bool InlinePlanner::submit_calibration(std::span<const estimation::MountObservation> observations,
                                       const geometry::Mount& nominal) {
  if (calibration_ready_) return false;
  fit(observations, nominal, calibration_, calibration_error_);
  calibration_ready_ = true;
  return true;
}

const estimation::MountCalibration* InlinePlanner::poll_calibration(const char*& error) {
  error = nullptr;
  if (!calibration_ready_) return nullptr;
  calibration_ready_ = false;
  error = calibration_error_;
  return calibration_error_ == nullptr ? &calibration_ : nullptr;
}

bool InlinePlanner::submit(const control::ApproachRequest& request) {
  if (ready_) return false;
  control::plan_approach(request, (*plans_)[slot_]);
  ready_ = true;
  return true;
}

const control::ApproachPlan* InlinePlanner::poll() {
  if (!ready_) return nullptr;
  ready_ = false;
  const control::ApproachPlan* plan = &(*plans_)[slot_];
  slot_ = 1 - slot_;
  return plan;
}

}  // namespace forklift::app
