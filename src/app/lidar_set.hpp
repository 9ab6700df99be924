#pragma once
// The configured Hokuyos as the daemon runs them: one driver Session per sensor on its own I/O
// thread (hokuyo::SensorThread), scans handed to the loop through the session's ScanPool. The
// loop thread drains the pools every cycle (poll), which is where perception will take them; the
// command-server thread reads each session's status (status_json).
#include <array>
#include <memory>
#include <span>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "app/config.hpp"
#include "hal/clock.hpp"
#include "hokuyo/scan_pool.hpp"
#include "hokuyo/sensor_thread.hpp"
#include "hokuyo/session.hpp"
#include "perception/scan_processor.hpp"

namespace forklift::app {

class SimWorld;

inline constexpr std::size_t kMaxLidars = 3;
// Each sensor has a fixed slot in the loop's arrays, whatever the configuration's order.
inline constexpr std::size_t kTineLidar = 0;   // horizontal, at the tines: pallets
inline constexpr std::size_t kLeftLidar = 1;   // vertical, left: truck beds
inline constexpr std::size_t kRightLidar = 2;  // vertical, right
// The slot of "tine", "left" or "right"; kMaxLidars for anything else.
std::size_t lidar_slot(std::string_view name);

// What the loop knows of one sensor (plain data, copied into the loop's status).
struct LidarLoopState {
  bool configured = false;
  double last_stamp_s = 0.0;    // capture time of step 0 of the newest scan (sensor clock, synced)
  double last_arrival_s = 0.0;  // loop time the newest scan was taken from the pool
  std::uint64_t scans = 0;
  std::uint16_t points = 0;        // steps of the newest scan
  std::uint16_t valid_points = 0;  // steps with a range
  double rate_hz = 0.0;            // smoothed scan rate
};

// A scan reached the loop at now_s: the slot's counters and its smoothed rate.
void note_scan(LidarLoopState& state, double stamp_s, double now_s, std::uint16_t points,
               std::uint16_t valid_points);

// Steps of `scan` with a range.
std::uint16_t valid_points(const hokuyo::Scan& scan);

// What the loop needs of the LIDARs: a poll per tick, each slot's state and what perception found
// in the scans. The daemon's PerceptionStage and the campaign's simulated feed are the real ones;
// lock-step tests supply scans on virtual time through their own.
class LidarFeed {
 public:
  virtual ~LidarFeed() = default;
  // Loop thread: takes every scan (or perception result) that arrived. Allocation-free.
  virtual void poll(double now_s) = 0;
  [[nodiscard]] virtual const std::array<LidarLoopState, kMaxLidars>& loop_state() const = 0;
  // What perception made of the scans the last poll() took (none without a perception stage).
  [[nodiscard]] virtual std::span<const perception::PerceptionEvent> events() const { return {}; }
  // Loop thread: what the mission wants perception to look for from now on.
  virtual void request(const perception::PerceptionRequest& /*request*/) {}
};

class LidarSet final : public LidarFeed {
 public:
  // Resolves "sim:NAME" through `sim` (which must then exist and outlive the set). Throws
  // std::runtime_error on a URL the driver does not accept.
  LidarSet(const Config& config, SimWorld* sim);
  ~LidarSet();
  LidarSet(const LidarSet&) = delete;
  LidarSet& operator=(const LidarSet&) = delete;

  void start();
  void stop();

  // Loop thread: takes every scan waiting in each pool. Allocation-free.
  void poll(double now_s) override;
  [[nodiscard]] const std::array<LidarLoopState, kMaxLidars>& loop_state() const override {
    return state_;
  }
  [[nodiscard]] std::size_t size() const { return sensors_.size(); }

  // Command-server thread only: each sensor's session status.
  nlohmann::json status_json();

  // The perception stage's side: sensor `i`'s pool (its consumer), slot and name.
  [[nodiscard]] hokuyo::ScanPool<8>& pool(std::size_t i) { return *sensors_[i].pool; }
  [[nodiscard]] std::size_t slot(std::size_t i) const { return sensors_[i].slot; }

 private:
  struct Sensor {
    std::string name;
    std::size_t slot = 0;
    std::string url;
    std::unique_ptr<hokuyo::ScanPool<8>> pool;
    std::unique_ptr<hokuyo::Session> session;
    std::unique_ptr<hokuyo::SensorThread> thread;
  };

  hal::MonotonicClock clock_;
  std::vector<Sensor> sensors_;
  std::array<LidarLoopState, kMaxLidars> state_{};
};

}  // namespace forklift::app
