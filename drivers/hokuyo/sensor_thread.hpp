#pragma once
// Runs one Session on its own I/O thread: wait for bytes (bounded), step with the host monotonic
// time, publish the session status as a latest value. Scans leave through the ScanPool the
// session was built with; the consumer (perception) reads them on its own thread.
#include <atomic>
#include <thread>

#include "hal/clock.hpp"
#include "hal/utility/triple_buffer.hpp"
#include "hokuyo/session.hpp"

namespace forklift::hokuyo {

class SensorThread {
 public:
  // The session and the clock must outlive the thread; start() begins stepping.
  SensorThread(Session& session, const hal::Clock& clock, double poll_s = 0.002)
      : session_(session), clock_(clock), poll_s_(poll_s) {}
  ~SensorThread() { stop(); }
  SensorThread(const SensorThread&) = delete;
  SensorThread& operator=(const SensorThread&) = delete;

  void start();
  void stop();
  // The latest status the I/O thread published (any one reader thread).
  const SessionStatus& status() { return status_.read(); }

 private:
  void run();

  Session& session_;
  const hal::Clock& clock_;
  double poll_s_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  hal::TripleBuffer<SessionStatus> status_;
};

}  // namespace forklift::hokuyo
