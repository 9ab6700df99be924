#include "app/perception_stage.hpp"

#include <chrono>

#include "core/loop_executor.hpp"

namespace forklift::app {

PerceptionStage::PerceptionStage(LidarSet& lidars, const perception::ScanProcessorConfig& config)
    : lidars_(lidars),
      processor_(config),
      ring_(std::make_unique<hal::SpscRing<Event, kRing>>()),
      events_(std::make_unique<std::array<perception::PerceptionEvent, kPerPoll>>()) {
  for (std::size_t i = 0; i < lidars_.size(); ++i) state_[lidars_.slot(i)].configured = true;
}

PerceptionStage::~PerceptionStage() {
  stop();
}

void PerceptionStage::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void PerceptionStage::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void PerceptionStage::request(const perception::PerceptionRequest& request) {
  requests_.write(request);
}

void PerceptionStage::run() {
  // The event is built in place in a preallocated slot: a PerceptionEvent is a few kilobytes.
  auto event = std::make_unique<Event>();
  for (;;) {
    bool any = false;
    for (std::size_t i = 0; i < lidars_.size(); ++i) {
      hokuyo::ScanPool<8>& pool = lidars_.pool(i);
      while (const hokuyo::Scan* scan = pool.front()) {
        any = true;
        const std::int64_t t0 = core::monotonic_ns();
        const perception::PerceptionRequest& request = requests_.read();
        processor_.process(lidars_.slot(i), *scan, request, event->event);
        if (recorder_ != nullptr) recorder_->scan(lidars_.slot(i), *scan, request, event->event);
        event->points = scan->count;
        event->valid = valid_points(*scan);
        pool.release();
        busy_ns_.fetch_add(core::monotonic_ns() - t0, std::memory_order_relaxed);
        processed_.fetch_add(1, std::memory_order_relaxed);
        if (!ring_->try_push(std::move(*event))) dropped_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    if (stop_.load(std::memory_order_relaxed)) return;
    // Scans come at 40 Hz per sensor; a millisecond's nap costs at most that much latency.
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void PerceptionStage::poll(double now_s) {
  event_count_ = 0;
  Event e;
  // Popped by value into the loop's own array: the ring slot is free again at once.
  while (event_count_ < kPerPoll && ring_->try_pop(e)) {
    note_scan(state_[e.event.slot], e.event.stamp_s, now_s, e.points, e.valid);
    (*events_)[event_count_++] = e.event;
  }
}

}  // namespace forklift::app
