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

void PlannerWorker::run() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(50), [this] {
        return stop_.load() || state_.load(std::memory_order_acquire) == 1;
      });
    }
    if (stop_.load()) return;
    if (state_.load(std::memory_order_acquire) != 1) continue;
    control::plan_approach(request_, (*plans_buffer_)[slot_]);
    plans_.fetch_add(1, std::memory_order_relaxed);
    state_.store(2, std::memory_order_release);
  }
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
