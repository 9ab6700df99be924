#pragma once
// A small SCIP 2.0 device written for the driver's tests: it answers VV / PP / II / QT / BM / RS /
// RB / TM0-2 / MD / ME over any ByteStream, streams a scan every 25 ms of its clock, keeps a 24-bit
// timer with an offset and a drift, and injects faults on request. Written from the reference page
// independently of the driver's decoder; it shares only the checksum and value encoders, which the
// codec tests pin to the golden vectors. Not thread-safe: one thread steps it.
#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hal/byte_stream.hpp"
#include "hal/clock.hpp"

namespace forklift::hokuyo::testing {

struct DeviceOptions {
  double timer_offset_ms = 1000.0;  // timer value at host time 0
  double drift_ppm = 0.0;           // timer runs (1 + drift) times host speed
  double scan_period_s = 0.025;
  std::string eol = "\n";         // reply line ending: "\n", "\r\n" or "\r"
  bool shuffle_version = false;   // VV lines in another order, plus an unknown key
  bool extra_parameters = false;  // unknown PP keys
  std::size_t trickle_max = 0;    // > 0: write at most rand(1..trickle_max) bytes per step
  std::uint64_t seed = 7;
};

// What the device did: the truth the tests compare against.
struct EmittedScan {
  std::uint32_t timestamp_ms;  // the 24-bit timer at step 0
  double capture_s;            // host time of step 0
  std::uint64_t index;         // scan number since the device started
};

class ScriptedDevice {
 public:
  ScriptedDevice(const hal::Clock& clock, DeviceOptions options = {});

  // A new connection (the previous one, if any, is dropped).
  void attach(std::unique_ptr<hal::ByteStream> stream);
  void detach();
  [[nodiscard]] bool attached() const { return stream_ != nullptr; }
  // Reads commands, answers them, emits due scans.
  void step();

  // Faults.
  void corrupt_next_scan() { corrupt_next_ = true; }
  void set_silent(bool silent) { silent_ = silent; }          // sends nothing, answers nothing
  void set_abnormal(bool abnormal) { abnormal_ = abnormal; }  // answers 0L until RB RB
  // Raw bytes queued between two replies (a foreign reply, noise).
  void inject(const std::string& bytes) { out_ += bytes; }

  [[nodiscard]] std::uint32_t timer_at(double host_s) const;
  [[nodiscard]] const std::vector<EmittedScan>& emitted() const { return emitted_; }
  [[nodiscard]] const std::vector<std::string>& commands() const { return commands_; }
  [[nodiscard]] bool streaming() const { return streaming_; }
  [[nodiscard]] int reboots() const { return reboots_; }
  // Values the device sends for step i of scan k (range mm, intensity).
  static std::uint32_t range_of(std::uint64_t scan, std::size_t step);
  static std::uint32_t intensity_of(std::uint64_t scan, std::size_t step);

 private:
  void on_command(const std::string& line, double now);
  void reply(const std::string& echo, const std::string& status,
             const std::vector<std::string>& lines = {});
  void emit_scan(double capture_s);
  void put_line(const std::string& text);     // text + eol
  void put_checked(const std::string& text);  // text + checksum + eol
  void flush();

  const hal::Clock& clock_;
  DeviceOptions options_;
  std::unique_ptr<hal::ByteStream> stream_;
  std::string in_;
  std::string out_;
  std::mt19937_64 rng_;

  bool streaming_ = false;
  bool time_adjust_ = false;
  bool silent_ = false;
  bool abnormal_ = false;
  bool corrupt_next_ = false;
  double last_rb_s_ = -10.0;
  int reboots_ = 0;
  std::string stream_command_;  // "MD" / "ME"
  std::string stream_tag_;
  unsigned start_ = 0, end_ = 0, cluster_ = 1;
  double next_capture_s_ = 0.0;
  std::uint64_t scan_index_ = 0;
  std::vector<EmittedScan> emitted_;
  std::vector<std::string> commands_;
};

}  // namespace forklift::hokuyo::testing
