#pragma once
// One Hokuyo sensor over a ByteStream: connect, stop whatever stream is running, read VV / PP / II,
// synchronise the clocks with TM0 / TM1 x N / TM2, stream MD or ME, and recover from every fault
// without a restart (docs/hokuyo.md has the state diagram and the recovery policy).
//
// A step(now)-driven object: step() reads what the stream has (non-blocking), advances the state
// machine with the explicit host time `now` and writes the next command. A per-sensor I/O thread
// (SensorThread) calls wait_for_input() and step() in a loop; tests call step() with a virtual
// clock. Scans are decoded straight into buffers handed out by a ScanSink (a ScanPool moves them
// to the consumer by index), so streaming allocates nothing.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hal/byte_stream.hpp"
#include "hal/result.hpp"
#include "hokuyo/scan.hpp"
#include "hokuyo/scip_codec.hpp"
#include "hokuyo/scip_decoder.hpp"
#include "hokuyo/time_sync.hpp"

namespace forklift::hokuyo {

// Opens the transport; called at every (re)connect. May block up to its own connect timeout, so it
// runs on the sensor's I/O thread.
using StreamFactory = std::function<Result<std::unique_ptr<hal::ByteStream>>()>;

// Where decoded scans go. acquire() hands out a buffer to decode into (nullptr when none is free:
// the scan is then decoded into a scratch buffer and dropped); publish() passes a complete scan on.
class ScanSink {
 public:
  virtual ~ScanSink() = default;
  virtual Scan* acquire() = 0;
  virtual void publish(Scan& scan) = 0;
};

enum class ScanMode : std::uint8_t {
  kRange,           // MD: ranges, 3-character encoding
  kRangeIntensity,  // ME: ranges and intensities
};

struct SessionConfig {
  std::uint32_t sensor_id = 0;
  ScanMode mode = ScanMode::kRange;
  int start_step = -1;  // -1: AMIN from PP
  int end_step = -1;    // -1: AMAX from PP
  std::uint8_t cluster = 1;
  bool stream = true;  // false: stop once VV / PP / II are read (state kReady)

  double reply_timeout_s = 0.5;   // a command's reply must end within this
  int retries = 2;                // resends of a command before the connection is re-opened
  double stall_periods = 2.5;     // silence while streaming, in scan periods, that is a stall
  int sync_exchanges = 8;         // TM1 exchanges per synchronisation
  double first_resync_s = 1.0;    // re-synchronise after this, then doubling ...
  double max_resync_s = 120.0;    // ... up to this interval
  double min_drift_span_s = 5.0;  // TM1 samples must span this before the drift is fitted
  double backoff_initial_s = 0.05;
  double backoff_max_s = 1.0;
  double reboot_wait_s = 1.0;  // after RB is accepted, before re-opening the connection
};

enum class SessionState : std::uint8_t {
  kDisconnected,  // waiting for the next connection attempt
  kStopping,      // QT sent: draining a running stream
  kReadingVersion,
  kReadingParameters,
  kReadingStatus,
  kTimeSync,   // TM0, TM1 x N, TM2
  kStarting,   // MD / ME sent, waiting for its acknowledgement
  kStreaming,  // scans arriving
  kReady,      // config.stream == false: VV / PP / II read, nothing more to do
  kRebooting,  // RB sent (the sensor reported 0L)
};
[[nodiscard]] const char* to_string(SessionState state);

// What VV / PP / II reported. Every line is kept as received, unknown keys included.
struct SensorInfo {
  std::string vendor, product, firmware, protocol, serial;  // VV
  std::string model;                                        // PP MODL
  std::uint32_t dmin_mm = 23;
  std::uint32_t dmax_mm = 60000;
  std::uint32_t ares = 1440;  // steps per revolution
  std::uint32_t amin = 0;
  std::uint32_t amax = 1080;
  std::uint32_t afrt = 540;
  std::uint32_t scan_rpm = 2400;
  std::vector<std::pair<std::string, std::string>> version, parameters, status;

  [[nodiscard]] double scan_period_s() const { return 60.0 / scan_rpm; }
  [[nodiscard]] double step_time_s() const { return 60.0 / (static_cast<double>(scan_rpm) * ares); }
};

struct SessionStatus {
  SessionState state = SessionState::kDisconnected;
  bool connected = false;
  bool stalled = false;  // no scan for stall_periods; cleared by the next scan
  std::uint64_t scans_published = 0;
  double last_scan_s = 0.0;  // host time the last scan arrived
  ScanErrorCounters errors{};
  ClockEstimate clock{};
  std::size_t sync_samples = 0;
  std::uint64_t syncs = 0;  // completed TM0..TM2 synchronisations
  scip::Status last_error_status = scip::Status::kOk;
  ErrorCode last_connect_error = ErrorCode::kIo;
  bool connect_failed = false;  // the last connection attempt failed
};

class Session {
 public:
  Session(SessionConfig config, StreamFactory factory, ScanSink& sink);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Advances the session to host time now_s. Never blocks (except inside the factory).
  void step(double now_s);
  // For the I/O thread: waits until the stream is readable, at most max_s (sleeps when there is
  // no stream).
  void wait_for_input(double max_s);

  [[nodiscard]] SessionState state() const { return state_; }
  [[nodiscard]] const SensorInfo& info() const { return info_; }
  [[nodiscard]] bool info_complete() const { return info_complete_; }
  [[nodiscard]] SessionStatus status() const;
  [[nodiscard]] const TimeSync& time_sync() const { return time_sync_; }
  [[nodiscard]] const SessionConfig& config() const { return config_; }

 private:
  enum class ReplyKind : std::uint8_t { kIgnore, kPending, kStream };
  struct Pending {
    bool active = false;
    scip::Command command = scip::Command::kUnknown;
    int time_mode = -1;
    std::array<char, 8> tag{};
    std::size_t tag_len = 0;
    double sent_s = 0.0;
    double deadline_s = 0.0;
    int attempts = 0;
    [[nodiscard]] std::string_view tag_view() const { return {tag.data(), tag_len}; }
  };

  void connect(double now);
  void lose_connection(double now);
  void handle(scip::Event event, double now);
  void on_reply(double now);
  void on_scan(double now);
  void check_timers(double now);
  void flush_tx();

  // Sends `command` (fresh tag) and makes it the pending request; attempts counts resends.
  void send(scip::Command command, int time_mode, double now, int attempts = 0);
  void resend(double now);
  void begin_stop(double now, bool read_info);
  void begin_time_sync(double now);
  void begin_stream(double now);
  void begin_reboot(double now);
  bool apply_parameters();
  void take_version();
  [[nodiscard]] scip::ScanRequest stream_request() const;
  [[nodiscard]] ScanErrorCounters counters() const;

  SessionConfig config_;
  StreamFactory factory_;
  ScanSink& sink_;
  std::unique_ptr<hal::ByteStream> stream_;
  std::unique_ptr<Scan> scratch_;
  Scan* current_ = nullptr;

  scip::Decoder decoder_;
  TimeSync time_sync_;
  SensorInfo info_;
  bool info_complete_ = false;
  std::vector<std::pair<std::string, std::string>> collecting_;

  SessionState state_ = SessionState::kDisconnected;
  Pending pending_;
  ReplyKind reply_kind_ = ReplyKind::kIgnore;
  bool read_info_ = true;
  bool reboot_requested_ = false;
  bool have_tm1_ = false;
  std::uint32_t tm1_raw_ = 0;
  int sync_done_ = 0;
  int stop_attempts_ = 0;  // QT rounds in this sync/start sequence (a second QT cures TM0)

  bool streaming_tag_valid_ = false;
  std::array<char, 8> stream_tag_{};
  std::size_t stream_tag_len_ = 0;
  scip::Command stream_command_ = scip::Command::kMD;

  std::uint32_t next_tag_ = 0;
  double next_connect_s_ = 0.0;
  double backoff_s_;
  bool ever_connected_ = false;
  double last_data_s_ = 0.0;
  double next_sync_s_ = 0.0;
  double resync_interval_s_;
  bool stalled_ = false;
  std::uint64_t published_ = 0;
  double last_scan_s_ = 0.0;
  std::uint64_t syncs_ = 0;
  scip::Status last_error_status_ = scip::Status::kOk;
  bool connect_failed_ = false;
  ErrorCode last_connect_error_ = ErrorCode::kIo;

  // Session-level counters; the decoder's are added in counters().
  std::uint64_t wrong_echoes_ = 0;
  std::uint64_t timeouts_ = 0;
  std::uint64_t reconnects_ = 0;
  std::uint64_t status_errors_ = 0;
  std::uint64_t sink_full_ = 0;

  std::array<std::uint8_t, 4096> rx_{};
  std::array<std::uint8_t, 256> tx_{};
  std::size_t tx_len_ = 0;
};

}  // namespace forklift::hokuyo
