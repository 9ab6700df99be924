#pragma once
// A simulated Hokuyo UTM-30LX(-EW) that speaks SCIP 2.0 (reference/hokuyo-scip.md): the states of
// a real unit (booting, idle, streaming, time-adjust, error), the reply rules and status codes,
// VV/PP/II, BM/QT/RS/RB, TM0-2, MD/MS/ME streams and GD/GS single scans, a scan every 25 ms of its
// own clock, a 24-bit millisecond timer with an offset and a drift, and fault injection.
//
// The device is a step machine with explicit time and no I/O: receive() takes the host's bytes,
// step() lets time pass, output() holds the bytes the device has sent. SimHokuyoServer puts it on
// a TCP socket or a pty; tests drive it on a virtual clock. One thread at a time.
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>

#include "hokuyo/scan.hpp"
#include "sim/lidar_model.hpp"

namespace forklift::sim {

enum class DeviceState : std::uint8_t { kBooting, kIdle, kStreaming, kTimeAdjust, kError };
const char* to_string(DeviceState state);

struct SimHokuyoParams {
  // VV
  std::string vendor = "Hokuyo Automatic Co.,Ltd.";
  std::string product = "SOKUIKI Sensor TOP-URG UTM-30LX-EW";
  std::string firmware = "1.1.3(28/Jun./2012)";
  std::string protocol = "SCIP 2.0";
  std::string serial = "H0000001";
  // PP
  std::string model = "UTM-30LX-EW";
  LidarGeometry geometry{};
  std::uint32_t scan_rpm = 2400;
  // II
  std::string link = "Ethernet 100 [Mbps]";

  double boot_time_s = 0.0;                // after power-on and after RB
  std::uint32_t timer_offset_ms = 0;       // timer value at power-on
  double drift_ppm = 0.0;                  // the device clock runs this much fast (+) or slow (-)
  double rb_window_s = 1.0;                // the second RB must follow the first within this time
  std::size_t max_output_bytes = 1 << 20;  // a client that stops reading loses scans beyond this
};

// Fills `out` with the ranges of one revolution: all steps amin..amax, first_step = amin. The
// device stamps it. `stamp_s` is the host time of step 0, `index` the revolution number.
using ScanSource = std::function<void(double stamp_s, std::uint64_t index, hokuyo::Scan& out)>;
// The sensor frame in the site frame at a host time.
using PoseProvider = std::function<Eigen::Isometry3d(double host_time_s)>;
// A scan source that renders the scene: the model must outlive the source.
ScanSource scene_scan_source(const LidarModel& model, PoseProvider pose);

class SimHokuyo {
 public:
  // Powers on at `power_on_s` (host seconds).
  SimHokuyo(SimHokuyoParams params, ScanSource source, double power_on_s);

  void receive(std::span<const std::uint8_t> bytes, double now_s);
  void receive(std::string_view bytes, double now_s);
  // Lets time pass up to now_s: finishes booting, completes revolutions, sends due scans.
  void step(double now_s);
  // The next moment step() has something to do (a revolution ends, boot or a stall ends).
  [[nodiscard]] double next_event_s() const;

  // Bytes sent and not yet taken by the transport.
  [[nodiscard]] const std::string& output() const { return output_; }
  void consume_output(std::size_t n) { output_.erase(0, n); }
  std::string take_output();

  // The client went away (TCP closed): a real unit stops streaming and waits for the next one.
  void connection_closed(double now_s);
  // True once after the device wants the connection closed (injected disconnect, reboot).
  bool take_disconnect_request();

  [[nodiscard]] DeviceState state() const { return state_; }
  [[nodiscard]] bool laser_on() const { return laser_on_; }
  // The RS-232C bit rate SS last set (bit/s); it changes nothing on a USB or Ethernet link.
  [[nodiscard]] std::uint32_t bit_rate() const { return bit_rate_; }
  [[nodiscard]] const SimHokuyoParams& params() const { return params_; }
  // The 24-bit timer at a host time, and its unwrapped value (ms, may exceed 2^24).
  [[nodiscard]] std::uint32_t timer_ms(double now_s) const;
  [[nodiscard]] double device_ms(double now_s) const;
  // Host time of step 0 of revolution k since the motor started.
  [[nodiscard]] double revolution_start_s(std::uint64_t k) const;
  [[nodiscard]] std::uint64_t scans_sent() const { return scans_sent_; }
  [[nodiscard]] std::uint64_t reboots() const { return reboots_; }

  // Called with every scan the device sends, stamped with the truth: stamp_s = host time of
  // step first_step, sensor_timestamp_ms = the timer value in the frame.
  void set_scan_observer(std::function<void(const hokuyo::Scan&)> observer) {
    observer_ = std::move(observer);
  }

  // Fault injection.
  void corrupt_checksums(std::uint32_t scans);  // the next scans each get one bad line checksum
  void drop_bytes(std::uint32_t bytes);         // the next scan loses this many bytes mid-frame
  void stall(double now_s, double duration_s);  // silent: no scans, no replies (inf = forever)
  void disconnect();                            // ask the transport to drop the client
  void enter_abnormal();                        // 0L until RB
  void set_boot_time(double seconds);           // for the next boot (slow boot)
  void reboot(double now_s);
  void set_timer_near_wrap(double now_s, std::uint32_t ms_before_wrap);

 private:
  void handle_line(std::string_view line, double now_s);
  void reply(std::string_view echo, std::string_view status);
  void reply_begin(std::string_view echo, std::string_view status);
  void handle_measurement(std::string_view echo, std::string_view cmd, std::string_view tag,
                          double now_s);
  void handle_single(std::string_view echo, std::string_view cmd, double now_s);
  void handle_tm(std::string_view echo, std::string_view cmd, double now_s);
  void handle_ii(std::string_view echo, double now_s);
  void handle_rb(std::string_view echo, double now_s);
  void handle_ss(std::string_view echo, std::string_view cmd);
  void handle_cr(std::string_view echo, std::string_view cmd);
  void stop_measurement();
  void complete_revolution(std::uint64_t k);
  void append_scan_data(const hokuyo::Scan& scan, bool intensity, bool multi_echo, int chars,
                        std::uint16_t start, std::uint16_t end, std::uint16_t cluster,
                        std::string& encoded) const;
  void emit_frame(const std::string& frame);
  void reset_timer(double now_s, std::uint32_t value_ms);
  void finish_boot();

  SimHokuyoParams params_;
  ScanSource source_;
  std::string output_;
  std::string input_line_;
  bool input_overflow_ = false;

  DeviceState state_ = DeviceState::kBooting;
  bool laser_on_ = false;
  double boot_end_s_ = 0.0;
  double timer_epoch_s_ = 0.0;  // host time when the timer read timer_base_ms_
  double timer_base_ms_ = 0.0;
  double motor_epoch_s_ = 0.0;  // host time of step 0 of revolution 0
  std::uint64_t next_revolution_ = 0;
  double last_rb_s_ = -std::numeric_limits<double>::infinity();
  // SCIP 2.0's default bit rate; RS and a reboot restore it.
  static constexpr std::uint32_t kDefaultBitRate = 115200;
  std::uint32_t bit_rate_ = kDefaultBitRate;

  // The running MD/MS/ME/ND/NE stream.
  struct Measurement {
    bool intensity = false;
    bool multi_echo = false;  // ND/NE: every echo of a step, '&' before the second and third
    int chars = 3;
    std::uint16_t start = 0, end = 0, cluster = 1;
    std::uint32_t interval = 0;
    std::uint32_t scans = 0;  // 0 = forever
    std::uint32_t remaining = 0;
    std::uint64_t first_revolution = 0;
    std::string echo_head;  // command up to the scan count
    std::string tag;        // ";..." or empty
  } measurement_;
  // A pending GD/GS/GE/HD/HE: answered with the first revolution that starts after the request.
  struct Single {
    bool pending = false;
    bool intensity = false;
    bool multi_echo = false;
    int chars = 3;
    std::uint16_t start = 0, end = 0, cluster = 1;
    std::uint64_t revolution = 0;
    std::string echo;
  } single_;

  hokuyo::Scan scan_{};
  std::uint64_t scans_sent_ = 0;
  std::uint64_t reboots_ = 0;
  std::function<void(const hokuyo::Scan&)> observer_;

  std::uint32_t corrupt_scans_ = 0;
  std::uint32_t drop_bytes_ = 0;
  double stall_until_s_ = -std::numeric_limits<double>::infinity();
  bool disconnect_requested_ = false;
};

}  // namespace forklift::sim
