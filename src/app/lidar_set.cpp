#include "app/lidar_set.hpp"

#include <stdexcept>

#include "app/sim_world.hpp"
#include "hokuyo/sensor_url.hpp"
#include "hokuyo/transport.hpp"

namespace forklift::app {

std::size_t lidar_slot(std::string_view name) {
  if (name == "tine") return kTineLidar;
  if (name == "left") return kLeftLidar;
  if (name == "right") return kRightLidar;
  return kMaxLidars;
}

LidarSet::LidarSet(const Config& config, SimWorld* sim) {
  for (const LidarSection& l : config.lidars) {
    if (sensors_.size() == kMaxLidars) break;
    Sensor s;
    s.name = l.name;
    s.slot = lidar_slot(l.name);
    if (s.slot >= kMaxLidars) throw std::logic_error("unknown LIDAR " + l.name);
    s.url = l.url;
    if (l.url.rfind("sim:", 0) == 0) {
      if (sim == nullptr) throw std::logic_error("sim: LIDAR without a simulated world");
      s.url = sim->lidar_url(l.name);
    }
    auto url = hokuyo::parse_sensor_url(s.url);
    if (!url.ok()) {
      throw std::runtime_error("lidar." + l.name + ": " + s.url + ": " + url.error().what);
    }
    hokuyo::SessionConfig session;
    session.sensor_id = static_cast<std::uint32_t>(sensors_.size());
    session.mode = l.intensity ? hokuyo::ScanMode::kRangeIntensity : hokuyo::ScanMode::kRange;
    s.pool = std::make_unique<hokuyo::ScanPool<8>>();
    s.session = std::make_unique<hokuyo::Session>(
        session, hokuyo::make_stream_factory(*url, hokuyo::TransportOptions{}), *s.pool);
    s.thread = std::make_unique<hokuyo::SensorThread>(*s.session, clock_);
    state_[s.slot].configured = true;
    sensors_.push_back(std::move(s));
  }
}

LidarSet::~LidarSet() {
  stop();
}

void LidarSet::start() {
  for (Sensor& s : sensors_) s.thread->start();
}

void LidarSet::stop() {
  for (Sensor& s : sensors_) s.thread->stop();
}

void note_scan(LidarLoopState& st, double stamp_s, double now_s, std::uint16_t points,
               std::uint16_t valid_points) {
  if (st.scans > 0 && stamp_s > st.last_stamp_s) {
    const double rate = 1.0 / (stamp_s - st.last_stamp_s);
    st.rate_hz = st.rate_hz == 0.0 ? rate : 0.9 * st.rate_hz + 0.1 * rate;
  }
  st.last_stamp_s = stamp_s;
  st.last_arrival_s = now_s;
  st.points = points;
  st.valid_points = valid_points;
  ++st.scans;
}

std::uint16_t valid_points(const hokuyo::Scan& scan) {
  std::uint16_t valid = 0;
  for (std::size_t k = 0; k < scan.count; ++k) {
    if (scan.valid(k)) ++valid;
  }
  return valid;
}

void LidarSet::poll(double now_s) {
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    LidarLoopState& st = state_[sensors_[i].slot];
    while (const hokuyo::Scan* scan = sensors_[i].pool->front()) {
      note_scan(st, scan->stamp_s, now_s, scan->count, valid_points(*scan));
      sensors_[i].pool->release();
    }
  }
}

nlohmann::json LidarSet::status_json() {
  nlohmann::json out = nlohmann::json::object();
  for (Sensor& s : sensors_) {
    const hokuyo::SessionStatus& st = s.thread->status();
    out[s.name] = {{"url", s.url},
                   {"state", hokuyo::to_string(st.state)},
                   {"connected", st.connected},
                   {"stalled", st.stalled},
                   {"scans", st.scans_published},
                   {"errors",
                    {{"checksum", st.errors.checksum},
                     {"malformed", st.errors.malformed},
                     {"dropped", st.errors.dropped},
                     {"resyncs", st.errors.resyncs},
                     {"timeouts", st.errors.timeouts},
                     {"reconnects", st.errors.reconnects},
                     {"status_errors", st.errors.status_errors}}},
                   {"clock",
                    {{"offset_ms", st.clock.offset_ms},
                     {"drift_ppm", st.clock.drift_ppm()},
                     {"syncs", st.syncs}}}};
  }
  return out;
}

}  // namespace forklift::app
