#include "hokuyo/session.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <memory>
#include <numbers>
#include <unordered_map>
#include <vector>

#include "core/alloc_counter.hpp"
#include "hal/fake/stream_pair.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "hokuyo/scan_pool.hpp"
#include "scripted_device.hpp"

namespace forklift::hokuyo {
namespace {

using testing::DeviceOptions;
using testing::ScriptedDevice;

struct Received {
  double stamp_s;
  double publish_s;
  std::uint32_t timestamp_ms;
  std::uint64_t counter;
  std::uint16_t count;
  float range0, range100;
  float intensity100;
  bool has_intensity;
  ScanErrorCounters errors;
};

// The session against the scripted device over an in-memory stream pair, on a virtual clock.
struct Rig {
  hal::VirtualClock clock{100.0};
  ScriptedDevice device;
  ScanPool<8> pool;
  std::unique_ptr<hal::StreamPair> pair;
  bool refuse = false;
  int connects = 0;
  std::vector<double> attempts;
  std::vector<Received> received;
  std::unique_ptr<Session> session;

  explicit Rig(DeviceOptions options = {}, SessionConfig config = {}) : device(clock, options) {
    session = std::make_unique<Session>(
        config,
        [this]() -> Result<std::unique_ptr<hal::ByteStream>> {
          attempts.push_back(clock.now());
          if (refuse) return Error{ErrorCode::kIo, ECONNREFUSED, "connection refused"};
          pair = std::make_unique<hal::StreamPair>();
          device.attach(pair->take_b());
          ++connects;
          return pair->take_a();
        },
        pool);
  }

  // Half a step for the device between two session steps: the reply latency is symmetric, as on
  // a real link, so the TM1 midpoint is unbiased.
  void tick(double dt) {
    clock.advance(dt / 2);
    device.step();
    clock.advance(dt / 2);
    session->step(clock.now());
    drain();
  }
  void drain() {
    while (const Scan* s = pool.front()) {
      received.push_back({s->stamp_s, s->publish_s, s->sensor_timestamp_ms, s->scan_counter,
                          s->count, s->ranges_m[0], s->ranges_m[100], s->intensities[100],
                          s->has_intensity, s->errors});
      pool.release();
    }
  }
  // Fine steps while commands are in flight (TM1 resolution), coarser while streaming.
  void run_for(double seconds) {
    const double end = clock.now() + seconds;
    while (clock.now() < end) {
      tick(session->state() == SessionState::kStreaming ? 0.002 : 0.0002);
    }
  }
  bool run_until(double max_s, const std::function<bool()>& done) {
    const double end = clock.now() + max_s;
    while (clock.now() < end) {
      if (done()) return true;
      tick(session->state() == SessionState::kStreaming ? 0.002 : 0.0002);
    }
    return done();
  }
  // The device's capture time for a received scan, matched by timer value (the newest match:
  // values repeat only across a reboot or a wrap).
  [[nodiscard]] const testing::EmittedScan* truth_of(const Received& r) {
    const auto& emitted = device.emitted();
    for (; indexed_ < emitted.size(); ++indexed_)
      by_timestamp_[emitted[indexed_].timestamp_ms] = indexed_;
    const auto it = by_timestamp_.find(r.timestamp_ms);
    return it == by_timestamp_.end() ? nullptr : &emitted[it->second];
  }
  std::unordered_map<std::uint32_t, std::size_t> by_timestamp_;
  std::size_t indexed_ = 0;
};

TEST(HokuyoSession, HandshakeReadsInfoSyncsAndStreams) {
  DeviceOptions options;
  options.shuffle_version = true;
  options.extra_parameters = true;
  options.eol = "\r\n";
  SessionConfig config;
  config.sensor_id = 2;
  Rig rig(options, config);
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 10; }));
  const auto& cmds = rig.device.commands();
  ASSERT_GE(cmds.size(), 13U);
  EXPECT_EQ(cmds[0].substr(0, 3), "QT;");
  EXPECT_EQ(cmds[1].substr(0, 3), "VV;");
  EXPECT_EQ(cmds[2].substr(0, 3), "PP;");
  EXPECT_EQ(cmds[3].substr(0, 3), "II;");
  EXPECT_EQ(cmds[4].substr(0, 4), "TM0;");
  for (int i = 5; i < 13; ++i) EXPECT_EQ(cmds[static_cast<std::size_t>(i)].substr(0, 4), "TM1;");
  EXPECT_EQ(cmds[13].substr(0, 4), "TM2;");
  EXPECT_EQ(cmds[14].substr(0, 16), "MD0000108001000;");

  const SensorInfo& info = rig.session->info();
  EXPECT_EQ(info.vendor, "Hokuyo Automatic Co.,Ltd.");
  EXPECT_EQ(info.serial, "H1234567");
  EXPECT_EQ(info.protocol, "SCIP 2.0");
  EXPECT_EQ(info.model, "UTM-30LX-EW");
  EXPECT_EQ(info.ares, 1440U);
  EXPECT_EQ(info.afrt, 540U);
  EXPECT_EQ(info.version.size(), 6U);     // the unknown key is kept
  EXPECT_EQ(info.parameters.size(), 9U);  // so is the unknown PP key
  EXPECT_EQ(info.status.size(), 7U);

  const Received& r = rig.received.back();
  EXPECT_EQ(r.count, 1081);
  EXPECT_EQ(r.counter, rig.received.size() - 1);
  EXPECT_FALSE(r.has_intensity);
  const auto* truth = rig.truth_of(r);
  ASSERT_NE(truth, nullptr);
  EXPECT_FLOAT_EQ(r.range0, static_cast<float>(ScriptedDevice::range_of(truth->index, 0)) * 1e-3F);
  EXPECT_FLOAT_EQ(r.range100,
                  static_cast<float>(ScriptedDevice::range_of(truth->index, 100)) * 1e-3F);
  EXPECT_NEAR(r.stamp_s, truth->capture_s, 1e-3);
  EXPECT_GT(r.publish_s, r.stamp_s);  // stamped at capture, not at arrival
  EXPECT_EQ(r.errors.checksum, 0U);
  EXPECT_EQ(rig.session->state(), SessionState::kStreaming);
  EXPECT_EQ(rig.session->status().errors.reconnects, 0U);
}

TEST(HokuyoSession, ScanGeometryComesFromParameters) {
  Rig rig;
  ScanPool<8>& pool = rig.pool;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.session->state() == SessionState::kStreaming; }));
  ASSERT_TRUE(rig.run_until(1.0, [&] {
    rig.session->step(rig.clock.now());
    return pool.ready() > 0 || !rig.received.empty();
  }));
  // Look at one full scan struct directly.
  Rig rig2;
  const Scan* scan = nullptr;
  for (int i = 0; i < 20000 && scan == nullptr; ++i) {
    rig2.clock.advance(0.0001);
    rig2.device.step();
    rig2.clock.advance(0.0001);
    rig2.session->step(rig2.clock.now());
    scan = rig2.pool.front();
  }
  ASSERT_NE(scan, nullptr);
  EXPECT_NEAR(scan->angle_min_rad, -135.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(scan->angle_increment_rad, 0.25 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(scan->angle_of(540), 0.0, 1e-12);
  EXPECT_NEAR(scan->time_increment_s, 0.025 / 1440.0, 1e-12);
  EXPECT_DOUBLE_EQ(scan->range_min_m, 0.023);
  EXPECT_DOUBLE_EQ(scan->range_max_m, 60.0);
  EXPECT_EQ(scan->codes[5], RangeCode::kNoObject);  // the device sends 1 at step 5
  EXPECT_FALSE(scan->valid(5));
  EXPECT_TRUE(scan->valid(6));
}

TEST(HokuyoSession, IntensityModeUsesMe) {
  SessionConfig config;
  config.mode = ScanMode::kRangeIntensity;
  Rig rig({}, config);
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 3; }));
  const Received& r = rig.received.back();
  EXPECT_TRUE(r.has_intensity);
  const auto* truth = rig.truth_of(r);
  ASSERT_NE(truth, nullptr);
  EXPECT_FLOAT_EQ(r.intensity100,
                  static_cast<float>(ScriptedDevice::intensity_of(truth->index, 100)));
  bool sent_me = false;
  for (const auto& c : rig.device.commands())
    sent_me = sent_me || c.rfind("ME0000108001000", 0) == 0;
  EXPECT_TRUE(sent_me);
}

TEST(HokuyoSession, FragmentedDeliveryGivesIdenticalScans) {
  DeviceOptions trickled;
  trickled.trickle_max = 1500;  // each device step sends a random slice: scans arrive in pieces
  Rig whole;
  Rig pieces(trickled);
  ASSERT_TRUE(whole.run_until(3.0, [&] { return whole.received.size() >= 20; }));
  ASSERT_TRUE(pieces.run_until(5.0, [&] { return pieces.received.size() >= 20; }));
  // Same content for the same device scan index, however the bytes were cut; stamps match
  // each rig's truth equally well.
  int compared = 0;
  for (const Received& a : whole.received) {
    const auto* ta = whole.truth_of(a);
    ASSERT_NE(ta, nullptr);
    EXPECT_NEAR(a.stamp_s, ta->capture_s, 1e-3);
    for (const Received& b : pieces.received) {
      const auto* tb = pieces.truth_of(b);
      ASSERT_NE(tb, nullptr);
      if (ta->index != tb->index) continue;
      EXPECT_NEAR(b.stamp_s, tb->capture_s, 1e-3);
      EXPECT_EQ(a.count, b.count);
      EXPECT_EQ(a.range0, b.range0);
      EXPECT_EQ(a.range100, b.range100);
      ++compared;
    }
  }
  EXPECT_GE(compared, 15);
  EXPECT_EQ(pieces.received.back().errors.checksum, 0U);
  EXPECT_EQ(pieces.received.back().errors.dropped, 0U);
  EXPECT_EQ(pieces.received.back().errors.resyncs, 0U);
}

TEST(HokuyoSession, DriftAndTimerWrapKeepCaptureTimesWithinOneMillisecond) {
  DeviceOptions options;
  options.drift_ppm = 100.0;
  // The 24-bit timer wraps about five simulated minutes in.
  options.timer_offset_ms = static_cast<double>(1 << 24) - 300000.0 - 100000.0 * 1.0001;
  Rig rig(options);
  rig.run_for(600.0);
  ASSERT_GT(rig.received.size(), 23000U);  // 40 Hz for 10 minutes, minus the resync gaps
  double worst = 0.0;
  bool wrapped = false;
  std::uint32_t previous = 0;
  for (const Received& r : rig.received) {
    const auto* truth = rig.truth_of(r);
    ASSERT_NE(truth, nullptr);
    worst = std::max(worst, std::fabs(r.stamp_s - truth->capture_s));
    wrapped = wrapped || r.timestamp_ms < previous;
    previous = r.timestamp_ms;
  }
  EXPECT_TRUE(wrapped);
  EXPECT_LT(worst, 1e-3);
  const SessionStatus status = rig.session->status();
  EXPECT_NEAR(status.clock.drift_ppm(), 100.0, 5.0);
  EXPECT_GE(status.syncs, 8U);
  EXPECT_EQ(status.errors.reconnects, 0U);
  EXPECT_EQ(status.errors.dropped, 0U);
}

TEST(HokuyoSession, ConnectsToASensorThatIsAlreadyStreaming) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 3; }));
  ASSERT_TRUE(rig.device.streaming());
  // A second client takes over (the daemon restarted): the device is still streaming for the
  // first one and keeps sending its scans until the new session's QT arrives.
  const std::size_t commands_before = rig.device.commands().size();
  ScanPool<8> pool;
  rig.session = std::make_unique<Session>(
      SessionConfig{},
      [&rig]() -> Result<std::unique_ptr<hal::ByteStream>> {
        rig.pair = std::make_unique<hal::StreamPair>();
        rig.device.attach(rig.pair->take_b());
        return rig.pair->take_a();
      },
      pool);
  std::size_t scans = 0;
  for (int i = 0; i < 20000 && scans < 5; ++i) {
    rig.clock.advance(0.0001);
    rig.device.step();
    rig.clock.advance(0.0001);
    rig.session->step(rig.clock.now());
    while (pool.front() != nullptr) {
      ++scans;
      pool.release();
    }
  }
  EXPECT_EQ(scans, 5U);
  EXPECT_EQ(rig.device.commands()[commands_before].substr(0, 3), "QT;");
  const SessionStatus status = rig.session->status();
  EXPECT_EQ(status.state, SessionState::kStreaming);
  EXPECT_EQ(status.errors.malformed, 0U);  // the old stream's scans were drained, not errors
  EXPECT_EQ(status.errors.timeouts, 0U);
}

TEST(HokuyoSession, CorruptedScanIsDroppedAndCountedWhileTheStreamContinues) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 5; }));
  const std::size_t before = rig.received.size();
  rig.device.corrupt_next_scan();
  rig.run_for(0.5);
  ASSERT_GT(rig.received.size(), before + 15);
  const Received& r = rig.received.back();
  EXPECT_EQ(r.errors.checksum, 1U);
  EXPECT_EQ(r.errors.dropped, 1U);
  EXPECT_EQ(r.errors.reconnects, 0U);
  // Exactly one device scan is missing, and the counter has no gap (it counts published scans).
  int missing = 0;
  for (std::size_t i = before - 1; i + 1 < rig.received.size(); ++i) {
    const auto* a = rig.truth_of(rig.received[i]);
    const auto* b = rig.truth_of(rig.received[i + 1]);
    ASSERT_TRUE(a && b);
    missing += static_cast<int>(b->index - a->index - 1);
    EXPECT_EQ(rig.received[i + 1].counter, rig.received[i].counter + 1);
  }
  EXPECT_EQ(missing, 1);
}

TEST(HokuyoSession, AbnormalStateRecoversThroughReboot) {
  SessionConfig config;
  config.reboot_wait_s = 0.3;
  Rig rig({}, config);
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 5; }));
  rig.device.set_abnormal(true);
  // The next command the session sends (its periodic resync QT) is answered 0L.
  ASSERT_TRUE(rig.run_until(5.0, [&] { return rig.device.reboots() == 1; }));
  const std::size_t at_reboot = rig.received.size();
  ASSERT_TRUE(rig.run_until(3.0, [&] { return rig.received.size() > at_reboot + 10; }));
  int rb = 0;
  for (const auto& c : rig.device.commands()) rb += c.rfind("RB", 0) == 0 ? 1 : 0;
  EXPECT_EQ(rb, 2);
  EXPECT_EQ(rig.session->state(), SessionState::kStreaming);
  EXPECT_EQ(rig.connects, 2);
  // The reboot restarted the sensor timer; stamps are right again after the new sync.
  const Received& r = rig.received.back();
  const auto* truth = rig.truth_of(r);
  ASSERT_NE(truth, nullptr);
  EXPECT_NEAR(r.stamp_s, truth->capture_s, 1e-3);
  EXPECT_GE(r.errors.status_errors, 1U);
}

TEST(HokuyoSession, StallIsReportedWithinThreeScanPeriods) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 5; }));
  rig.device.set_silent(true);
  const double silenced = rig.clock.now();
  const double last_scan = rig.session->status().last_scan_s;
  ASSERT_TRUE(rig.run_until(1.0, [&] { return rig.session->status().stalled; }));
  EXPECT_LE(rig.clock.now() - last_scan, 3 * 0.025);
  EXPECT_GE(rig.session->status().errors.timeouts, 1U);
  EXPECT_GT(rig.clock.now(), silenced);
  // The device comes back: the session recovers on its own.
  rig.device.set_silent(false);
  const std::size_t before = rig.received.size();
  ASSERT_TRUE(rig.run_until(4.0, [&] { return rig.received.size() > before + 5; }));
  EXPECT_FALSE(rig.session->status().stalled);
}

TEST(HokuyoSession, LostConnectionReopensWithBackoff) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 5; }));
  // The device is killed: the link drops and connecting is refused for 1.5 s.
  rig.refuse = true;
  rig.pair->disconnect();
  rig.device.detach();
  const double killed = rig.clock.now();
  rig.run_for(1.5);
  EXPECT_EQ(rig.session->state(), SessionState::kDisconnected);
  EXPECT_TRUE(rig.session->status().connect_failed);
  ASSERT_GE(rig.attempts.size(), 5U);
  // Attempts back off: each gap at least as long as the one before (up to the cap).
  for (std::size_t i = 3; i + 1 < rig.attempts.size(); ++i) {
    EXPECT_GE(rig.attempts[i + 1] - rig.attempts[i], rig.attempts[i] - rig.attempts[i - 1] - 1e-3);
    EXPECT_LE(rig.attempts[i + 1] - rig.attempts[i], 1.0 + 1e-3);
  }
  EXPECT_LT(rig.attempts.size(), 20U);  // no reconnect storm
  rig.refuse = false;
  const double restarted = rig.clock.now();
  const std::size_t before = rig.received.size();
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() > before; }));
  EXPECT_LT(rig.clock.now() - restarted, 2.0);
  EXPECT_EQ(rig.received.back().errors.reconnects, 1U);
  EXPECT_GT(killed, 0.0);
}

TEST(HokuyoSession, UnsolicitedReplyIsCountedAndSkipped) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 3; }));
  const std::size_t before = rig.received.size();
  // A reply to a command this session never sent (wrong echo), then line noise: both skipped
  // and counted, the stream unaffected.
  rig.device.inject("VV;ZZ9\n00P\nPROT:SCIP 2.0;N\n\n");
  rig.device.inject("%%noise%%\n");
  rig.run_for(0.3);
  EXPECT_GT(rig.received.size(), before + 8);
  const Received& r = rig.received.back();
  EXPECT_EQ(r.errors.malformed, 1U);
  EXPECT_EQ(r.errors.resyncs, 1U);
  EXPECT_EQ(r.errors.dropped, 0U);
  EXPECT_EQ(r.errors.reconnects, 0U);
}

TEST(HokuyoSession, StreamingDoesNotAllocate) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(2.0, [&] { return rig.received.size() >= 3; }));
  std::uint64_t allocations = 0;
  std::size_t scans = 0;
  for (int i = 0; i < 500; ++i) {  // one simulated second at 2 ms steps
    rig.clock.advance(0.001);
    rig.device.step();
    rig.clock.advance(0.001);
    const std::uint64_t before = core::alloc_counter::thread_count();
    {
      core::alloc_counter::ScopedCounting counting;
      rig.session->step(rig.clock.now());
      while (rig.pool.front() != nullptr) {
        ++scans;
        rig.pool.release();
      }
    }
    allocations += core::alloc_counter::thread_count() - before;
  }
  EXPECT_GE(scans, 35U);
  EXPECT_EQ(allocations, 0U);
}

TEST(HokuyoSession, InfoOnlyModeStopsWhenReady) {
  SessionConfig config;
  config.stream = false;
  Rig rig({}, config);
  ASSERT_TRUE(rig.run_until(1.0, [&] { return rig.session->state() == SessionState::kReady; }));
  EXPECT_TRUE(rig.session->info_complete());
  EXPECT_EQ(rig.session->info().product, "SOKUIKI Sensor TOP-URG UTM-30LX-EW");
  rig.run_for(0.5);
  EXPECT_TRUE(rig.received.empty());
  EXPECT_FALSE(rig.device.streaming());
}

}  // namespace
}  // namespace forklift::hokuyo
