#pragma once
// Frames <-> message structs for the drive-by-wire protocol of forklift.dbc. Pure and
// allocation-free except describe(), which formats text for tools (never call it on the loop).
//
// Frame layout shared by every message: 11-bit id, 8 data bytes, Intel (little-endian) signals,
// 4-bit rolling counter in bits 48..51 (low nibble of byte 6), CRC-8 SAE J1850 in byte 7.
// The CRC covers, in this order: id & 0xFF, (id >> 8) & 0xFF, data[0] .. data[6]
// (poly 0x1D, init 0xFF, xorout 0xFF; see crc8.hpp), so a payload replayed on another id fails.
//
// Encoding saturates: a physical value outside a signal's [min, max] is sent as min or max, a
// value between two steps is rounded to the nearest step, NaN is sent as 0 (clamped to the range).
// Decoding never saturates: a raw value outside [min, max], or an enum value without a name, is an
// error (kOutOfRange).
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "hal/can_bus.hpp"
#include "hal/result.hpp"
#include "vehicle/messages.hpp"

namespace forklift::vehicle {

inline constexpr std::uint8_t kFrameLength = 8;
inline constexpr std::uint8_t kCounterStartBit = 48;
inline constexpr std::uint8_t kCrcByte = 7;

// ---- Encoding
// ------------------------------------------------------------------------------------- counter:
// the rolling counter to send (only its low 4 bits are used).
hal::CanFrame encode(const SteeringCommand& msg, std::uint8_t counter);
hal::CanFrame encode(const DriveCommand& msg, std::uint8_t counter);
hal::CanFrame encode(const MastCommand& msg, std::uint8_t counter);
hal::CanFrame encode(const ControllerHeartbeat& msg, std::uint8_t counter);
hal::CanFrame encode(const WheelReport& msg, std::uint8_t counter);
hal::CanFrame encode(const SteeringReport& msg, std::uint8_t counter);
hal::CanFrame encode(const YawRateReport& msg, std::uint8_t counter);
hal::CanFrame encode(const MastReport& msg, std::uint8_t counter);
hal::CanFrame encode(const SystemState& msg, std::uint8_t counter);
hal::CanFrame encode(const Message& msg, std::uint8_t counter);

// Writes the counter and the CRC of an 8-byte frame in place (used by encode; handy for tests and
// fault injection that alter a payload and want it to stay valid).
void seal(hal::CanFrame& frame, std::uint8_t counter);
// CRC of the frame as defined above (ignores data[7]).
std::uint8_t frame_crc(const hal::CanFrame& frame);

// ---- Decoding
// -------------------------------------------------------------------------------------
enum class DecodeFault : std::uint8_t {
  kNone,         // the Error did not come from decode()
  kUnknownId,    // not a frame of forklift.dbc (includes extended ids)
  kWrongLength,  // DLC differs from the DBC's
  kBadCrc,       // CRC byte does not match
  kOutOfRange,   // a raw value outside its signal's [min, max] or an unnamed enum value
};

// decode() errors: ErrorCode kNotFound (unknown id) or kMalformed (the others) with one of these
// static texts in Error::what; decode_fault() tells them apart.
inline constexpr char kUnknownIdText[] = "vehicle: unknown CAN id";
inline constexpr char kWrongLengthText[] = "vehicle: wrong frame length";
inline constexpr char kBadCrcText[] = "vehicle: bad CRC";
inline constexpr char kOutOfRangeText[] = "vehicle: signal out of range";

Result<Message> decode(const hal::CanFrame& frame);
DecodeFault decode_fault(const Error& error);
const char* to_string(DecodeFault fault);

// Id of the message a variant holds.
std::uint32_t message_id(const Message& msg);
// Counter a decoded message arrived with.
std::uint8_t message_counter(const Message& msg);

// ---- Counters
// ------------------------------------------------------------------------------------- Sender
// side: 0, 1, ..., 15, 0, ...
class RollingCounter {
 public:
  std::uint8_t next() {
    const std::uint8_t value = value_;
    value_ = static_cast<std::uint8_t>((value_ + 1U) & 0x0FU);
    return value;
  }
  [[nodiscard]] std::uint8_t peek() const { return value_; }

 private:
  std::uint8_t value_ = 0;
};

enum class CounterVerdict : std::uint8_t {
  kFirst,     // first frame seen: accepted
  kNext,      // previous + 1 (mod 16): accepted
  kJump,      // accepted, frames in between counted as lost
  kRepeated,  // same as the previous: rejected (stale / replayed frame)
};

[[nodiscard]] constexpr bool accepted(CounterVerdict verdict) {
  return verdict != CounterVerdict::kRepeated;
}

// Receiver side, one per message id.
class CounterCheck {
 public:
  CounterVerdict check(std::uint8_t counter);
  void reset() { *this = CounterCheck{}; }
  [[nodiscard]] std::uint64_t lost_frames() const { return lost_; }
  [[nodiscard]] std::uint64_t repeats() const { return repeats_; }
  [[nodiscard]] std::uint64_t accepted_frames() const { return accepted_; }

 private:
  bool seen_ = false;
  std::uint8_t last_ = 0;
  std::uint64_t lost_ = 0;
  std::uint64_t repeats_ = 0;
  std::uint64_t accepted_ = 0;
};

// ---- The message catalog: what the codec implements (the drift test holds it against the DBC) ---
enum class Node : std::uint8_t { kForkliftd, kTruck };

struct ValueName {
  std::int64_t raw;
  std::string_view name;  // the DBC VAL_ text
};

struct SignalInfo {
  std::string_view name;   // DBC signal name
  std::uint8_t start_bit;  // Intel: least significant bit
  std::uint8_t length;
  bool is_signed;
  double scale;
  double offset;
  double min;
  double max;
  std::string_view unit;
  std::span<const ValueName> values;  // empty unless the DBC has a VAL_ table for it
};

struct MessageInfo {
  std::string_view name;  // DBC message name
  std::uint32_t id;
  std::uint8_t length;
  std::uint16_t cycle_ms;
  Node sender;
  std::span<const SignalInfo> signals;  // includes the counter and the CRC signals
};

std::span<const MessageInfo> message_catalog();
const MessageInfo* find_message(std::uint32_t id);  // nullptr when unknown

// Per-id counter checks for every message of the catalog (fixed storage, no allocation).
class CounterTracker {
 public:
  // Ids outside the catalog are not tracked: always kFirst.
  CounterVerdict check(std::uint32_t id, std::uint8_t counter);
  [[nodiscard]] const CounterCheck* find(std::uint32_t id) const;
  void reset();

  static constexpr std::size_t kCapacity = 16;  // >= message_catalog().size()

 private:
  std::array<CounterCheck, kCapacity> checks_{};
};

// ---- Text for tools
// --------------------------------------------------------------------------------- One line:
// "0x100 SteeringCmd SteerCmdEnable=1 SteerCmdAngle=0.2500 rad ... crc=ok". Unknown ids and wrong
// lengths are described as such; never fails.
std::string describe(const hal::CanFrame& frame);

}  // namespace forklift::vehicle
