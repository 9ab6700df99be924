#include "vehicle/codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <type_traits>

#include "vehicle/crc8.hpp"

namespace forklift::vehicle {
namespace {

// ---- Signal table: the codec's copy of forklift.dbc (the drift test keeps the two equal)
// ---------

constexpr std::array<ValueName, 3> kDirectionValues{
    {{0, "NEUTRAL"}, {1, "FORWARD"}, {2, "REVERSE"}}};
constexpr std::array<ValueName, 4> kControllerStateValues{
    {{0, "STARTING"}, {1, "RUNNING"}, {2, "STOPPING"}, {3, "FAULT"}}};
constexpr std::array<ValueName, 4> kModeValues{
    {{0, "MANUAL"}, {1, "READY"}, {2, "ACTIVE"}, {3, "FAULT"}}};
constexpr std::array<ValueName, 10> kReasonValues{{{0, "NONE"},
                                                   {1, "WAIT_ENABLE_EDGE"},
                                                   {2, "COMMAND_TIMEOUT"},
                                                   {3, "BAD_CRC"},
                                                   {4, "BAD_COUNTER"},
                                                   {5, "ESTOP"},
                                                   {6, "OVERRIDE_ACTIVE"},
                                                   {7, "OVERRIDE_LATCHED"},
                                                   {8, "MANUAL_MODE"},
                                                   {9, "ACTUATOR_FAULT"}}};

constexpr SignalInfo flag(std::string_view name, std::uint8_t bit) {
  return {name, bit, 1, false, 1.0, 0.0, 0.0, 1.0, "", {}};
}
constexpr SignalInfo counter(std::string_view name) {
  return {name, kCounterStartBit, 4, false, 1.0, 0.0, 0.0, 15.0, "", {}};
}
constexpr SignalInfo crc(std::string_view name) {
  return {name, kCrcByte * 8, 8, false, 1.0, 0.0, 0.0, 255.0, "", {}};
}

// SteeringCmd 0x100
constexpr SignalInfo kSteerCmdEnable = flag("SteerCmdEnable", 0);
constexpr SignalInfo kSteerCmdClear = flag("SteerCmdClear", 1);
constexpr SignalInfo kSteerCmdAngle{"SteerCmdAngle", 8, 16, true, 0.0001, 0.0, -1.6, 1.6,
                                    "rad",           {}};
// DriveCmd 0x101
constexpr SignalInfo kDriveCmdEnable = flag("DriveCmdEnable", 0);
constexpr SignalInfo kDriveCmdClear = flag("DriveCmdClear", 1);
constexpr SignalInfo kDriveCmdDirection{"DriveCmdDirection", 2, 2, false, 1.0, 0.0, 0.0, 2.0, "",
                                        kDirectionValues};
constexpr SignalInfo kDriveCmdSpeed{"DriveCmdSpeed", 8, 16, false, 0.001, 0.0, 0.0, 5.0, "m/s", {}};
constexpr SignalInfo kDriveCmdBrake{"DriveCmdBrake", 24, 8, false, 0.004, 0.0, 0.0, 1.0, "", {}};
// MastCmd 0x102
constexpr SignalInfo kMastCmdEnable = flag("MastCmdEnable", 0);
constexpr SignalInfo kMastCmdClear = flag("MastCmdClear", 1);
constexpr SignalInfo kMastCmdLiftVelocity{
    "MastCmdLiftVelocity", 8, 16, true, 0.001, 0.0, -0.6, 0.6, "m/s", {}};
constexpr SignalInfo kMastCmdTiltAngle{
    "MastCmdTiltAngle", 24, 16, true, 0.0001, 0.0, -0.2, 0.1, "rad", {}};
// ControllerHeartbeat 0x103
constexpr SignalInfo kHeartbeatEnable = flag("HeartbeatEnable", 0);
constexpr SignalInfo kHeartbeatClear = flag("HeartbeatClear", 1);
constexpr SignalInfo kHeartbeatState{"HeartbeatState",      2, 2, false, 1.0, 0.0, 0.0, 3.0, "",
                                     kControllerStateValues};
// WheelReport 0x200
constexpr SignalInfo kWheelSpeed{"WheelSpeed", 0, 16, true, 0.001, 0.0, -10.0, 10.0, "m/s", {}};
constexpr SignalInfo kWheelEncoder{"WheelEncoder", 16,      32, false, 1.0, 0.0, 0.0,
                                   4294967295.0,   "ticks", {}};
// SteeringReport 0x201
constexpr SignalInfo kSteerRptAngle{"SteerRptAngle", 0, 16, true, 0.0001, 0.0, -1.7, 1.7,
                                    "rad",           {}};
constexpr SignalInfo kSteerRptAngleCmd{
    "SteerRptAngleCmd", 16, 16, true, 0.0001, 0.0, -1.6, 1.6, "rad", {}};
// YawRateReport 0x202
constexpr SignalInfo kYawRate{"YawRate", 0, 16, true, 0.0001, 0.0, -3.2, 3.2, "rad/s", {}};
// MastReport 0x210
constexpr SignalInfo kMastRptHeight{"MastRptHeight", 0, 16, false, 0.001, 0.0, 0.0, 8.0, "m", {}};
constexpr SignalInfo kMastRptTilt{"MastRptTilt", 16, 16, true, 0.0001, 0.0, -0.3, 0.3, "rad", {}};
constexpr SignalInfo kMastRptLiftVelocity{
    "MastRptLiftVelocity", 32, 16, true, 0.001, 0.0, -1.0, 1.0, "m/s", {}};
// SystemState 0x220
constexpr SignalInfo kSysMode{"SysMode", 0, 2, false, 1.0, 0.0, 0.0, 3.0, "", kModeValues};
constexpr SignalInfo kSysEstop = flag("SysEstop", 2);
constexpr SignalInfo kSysOverrideActive = flag("SysOverrideActive", 3);
constexpr SignalInfo kSysOverrideLatched = flag("SysOverrideLatched", 4);
constexpr SignalInfo kSysReason{"SysReason", 8, 8, false, 1.0, 0.0, 0.0, 9.0, "", kReasonValues};
constexpr SignalInfo kSysCommandAge{"SysCommandAge", 16,   16, false, 1.0, 0.0, 0.0,
                                    65535.0,         "ms", {}};

constexpr std::array kSteeringCmdSignals{kSteerCmdEnable, kSteerCmdClear, kSteerCmdAngle,
                                         counter("SteerCmdCounter"), crc("SteerCmdCrc")};
constexpr std::array kDriveCmdSignals{kDriveCmdEnable,   kDriveCmdClear, kDriveCmdDirection,
                                      kDriveCmdSpeed,    kDriveCmdBrake, counter("DriveCmdCounter"),
                                      crc("DriveCmdCrc")};
constexpr std::array kMastCmdSignals{kMastCmdEnable,
                                     kMastCmdClear,
                                     kMastCmdLiftVelocity,
                                     kMastCmdTiltAngle,
                                     counter("MastCmdCounter"),
                                     crc("MastCmdCrc")};
constexpr std::array kHeartbeatSignals{kHeartbeatEnable, kHeartbeatClear, kHeartbeatState,
                                       counter("HeartbeatCounter"), crc("HeartbeatCrc")};
constexpr std::array kWheelSignals{kWheelSpeed, kWheelEncoder, counter("WheelCounter"),
                                   crc("WheelCrc")};
constexpr std::array kSteerRptSignals{kSteerRptAngle, kSteerRptAngleCmd, counter("SteerRptCounter"),
                                      crc("SteerRptCrc")};
constexpr std::array kYawRateSignals{kYawRate, counter("YawRateCounter"), crc("YawRateCrc")};
constexpr std::array kMastRptSignals{kMastRptHeight, kMastRptTilt, kMastRptLiftVelocity,
                                     counter("MastRptCounter"), crc("MastRptCrc")};
constexpr std::array kSysSignals{
    kSysMode,   kSysEstop,      kSysOverrideActive,    kSysOverrideLatched,
    kSysReason, kSysCommandAge, counter("SysCounter"), crc("SysCrc")};

constexpr std::uint16_t kCommandCycleMs = 10;
const std::array<MessageInfo, 9> kCatalog{{
    {"SteeringCmd", SteeringCommand::kId, kFrameLength, kCommandCycleMs, Node::kForkliftd,
     kSteeringCmdSignals},
    {"DriveCmd", DriveCommand::kId, kFrameLength, kCommandCycleMs, Node::kForkliftd,
     kDriveCmdSignals},
    {"MastCmd", MastCommand::kId, kFrameLength, kCommandCycleMs, Node::kForkliftd, kMastCmdSignals},
    {"ControllerHeartbeat", ControllerHeartbeat::kId, kFrameLength, kCommandCycleMs,
     Node::kForkliftd, kHeartbeatSignals},
    {"WheelReport", WheelReport::kId, kFrameLength, 10, Node::kTruck, kWheelSignals},
    {"SteeringReport", SteeringReport::kId, kFrameLength, 10, Node::kTruck, kSteerRptSignals},
    {"YawRateReport", YawRateReport::kId, kFrameLength, 10, Node::kTruck, kYawRateSignals},
    {"MastReport", MastReport::kId, kFrameLength, 20, Node::kTruck, kMastRptSignals},
    {"SystemState", SystemState::kId, kFrameLength, 50, Node::kTruck, kSysSignals},
}};
static_assert(std::tuple_size_v<decltype(kCatalog)> <= CounterTracker::kCapacity);
static_assert(std::variant_size_v<Message> == std::tuple_size_v<decltype(kCatalog)>);

// ---- Bits ---------------------------------------------------------------------------------------

std::uint64_t payload_word(const hal::CanFrame& frame) {
  std::uint64_t word = 0;
  for (std::size_t i = 0; i < frame.data.size(); ++i) {
    word |= static_cast<std::uint64_t>(frame.data[i]) << (8U * i);
  }
  return word;
}

constexpr std::uint64_t bit_mask(std::uint8_t length) {
  return length >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << length) - 1U);
}

void put_bits(hal::CanFrame& frame, std::uint8_t start, std::uint8_t length, std::uint64_t raw) {
  std::uint64_t word = payload_word(frame);
  const std::uint64_t mask = bit_mask(length) << start;
  word = (word & ~mask) | ((raw << start) & mask);
  for (std::size_t i = 0; i < frame.data.size(); ++i) {
    frame.data[i] = static_cast<std::uint8_t>((word >> (8U * i)) & 0xFFU);
  }
}

// The signal's raw value as an integer, sign-extended for signed signals.
std::int64_t get_raw(std::uint64_t word, const SignalInfo& s) {
  const std::uint64_t bits = (word >> s.start_bit) & bit_mask(s.length);
  if (s.is_signed && s.length < 64 && ((bits >> (s.length - 1U)) & 1U) != 0) {
    return static_cast<std::int64_t>(bits | ~bit_mask(s.length));
  }
  return static_cast<std::int64_t>(bits);
}

std::int64_t to_raw(const SignalInfo& s, double physical) {
  return static_cast<std::int64_t>(std::llround((physical - s.offset) / s.scale));
}
std::int64_t raw_min(const SignalInfo& s) {
  return to_raw(s, s.min);
}
std::int64_t raw_max(const SignalInfo& s) {
  return to_raw(s, s.max);
}

void put(hal::CanFrame& frame, const SignalInfo& s, double physical) {
  if (std::isnan(physical)) {
    physical = 0.0;
  }
  physical = std::clamp(physical, s.min, s.max);
  const std::int64_t raw = std::clamp(to_raw(s, physical), raw_min(s), raw_max(s));
  put_bits(frame, s.start_bit, s.length, static_cast<std::uint64_t>(raw));
}

void put(hal::CanFrame& frame, const SignalInfo& s, bool value) {
  put_bits(frame, s.start_bit, s.length, value ? 1U : 0U);
}

template <typename Enum>
requires std::is_enum_v<Enum>
void put(hal::CanFrame& frame, const SignalInfo& s, Enum value) {
  put(frame, s, static_cast<double>(static_cast<std::underlying_type_t<Enum>>(value)));
}

bool named(const SignalInfo& s, std::int64_t raw) {
  return s.values.empty() || std::any_of(s.values.begin(), s.values.end(),
                                         [raw](const ValueName& v) { return v.raw == raw; });
}

// Reads signals of one frame; remembers whether any was out of range.
class Reader {
 public:
  explicit Reader(const hal::CanFrame& frame) : word_(payload_word(frame)) {}

  std::int64_t raw(const SignalInfo& s) {
    const std::int64_t value = get_raw(word_, s);
    if (value < raw_min(s) || value > raw_max(s) || !named(s, value)) {
      in_range_ = false;
    }
    return value;
  }
  double physical(const SignalInfo& s) { return static_cast<double>(raw(s)) * s.scale + s.offset; }
  bool flag(const SignalInfo& s) { return raw(s) != 0; }
  template <typename Enum>
  Enum enumeration(const SignalInfo& s) {
    return static_cast<Enum>(static_cast<std::underlying_type_t<Enum>>(raw(s)));
  }
  [[nodiscard]] std::uint8_t counter() const {
    return static_cast<std::uint8_t>((word_ >> kCounterStartBit) & 0x0FU);
  }
  [[nodiscard]] bool in_range() const { return in_range_; }

 private:
  std::uint64_t word_;
  bool in_range_ = true;
};

hal::CanFrame blank(std::uint32_t id) {
  hal::CanFrame frame;
  frame.id = id;
  frame.extended = false;
  frame.len = kFrameLength;
  return frame;
}

// ---- Decoders -----------------------------------------------------------------------------------

template <typename T>
void stamp(T& msg, const Reader& reader, const hal::CanFrame& frame) {
  msg.counter = reader.counter();
  msg.stamp_s = frame.stamp_s;
}

Message decode_known(const hal::CanFrame& frame, Reader& r) {
  switch (frame.id) {
    case SteeringCommand::kId: {
      SteeringCommand m;
      m.enable = r.flag(kSteerCmdEnable);
      m.clear = r.flag(kSteerCmdClear);
      m.angle_rad = r.physical(kSteerCmdAngle);
      stamp(m, r, frame);
      return m;
    }
    case DriveCommand::kId: {
      DriveCommand m;
      m.enable = r.flag(kDriveCmdEnable);
      m.clear = r.flag(kDriveCmdClear);
      m.direction = r.enumeration<Direction>(kDriveCmdDirection);
      m.speed_mps = r.physical(kDriveCmdSpeed);
      m.brake_ratio = r.physical(kDriveCmdBrake);
      stamp(m, r, frame);
      return m;
    }
    case MastCommand::kId: {
      MastCommand m;
      m.enable = r.flag(kMastCmdEnable);
      m.clear = r.flag(kMastCmdClear);
      m.lift_velocity_mps = r.physical(kMastCmdLiftVelocity);
      m.tilt_angle_rad = r.physical(kMastCmdTiltAngle);
      stamp(m, r, frame);
      return m;
    }
    case ControllerHeartbeat::kId: {
      ControllerHeartbeat m;
      m.enable = r.flag(kHeartbeatEnable);
      m.clear = r.flag(kHeartbeatClear);
      m.state = r.enumeration<ControllerState>(kHeartbeatState);
      stamp(m, r, frame);
      return m;
    }
    case WheelReport::kId: {
      WheelReport m;
      m.speed_mps = r.physical(kWheelSpeed);
      m.encoder_ticks = static_cast<std::uint32_t>(r.raw(kWheelEncoder));
      stamp(m, r, frame);
      return m;
    }
    case SteeringReport::kId: {
      SteeringReport m;
      m.angle_rad = r.physical(kSteerRptAngle);
      m.commanded_angle_rad = r.physical(kSteerRptAngleCmd);
      stamp(m, r, frame);
      return m;
    }
    case YawRateReport::kId: {
      YawRateReport m;
      m.yaw_rate_radps = r.physical(kYawRate);
      stamp(m, r, frame);
      return m;
    }
    case MastReport::kId: {
      MastReport m;
      m.height_m = r.physical(kMastRptHeight);
      m.tilt_angle_rad = r.physical(kMastRptTilt);
      m.lift_velocity_mps = r.physical(kMastRptLiftVelocity);
      stamp(m, r, frame);
      return m;
    }
    default: {  // SystemState: decode() has checked the id against the catalog
      SystemState m;
      m.mode = r.enumeration<Mode>(kSysMode);
      m.estop = r.flag(kSysEstop);
      m.override_active = r.flag(kSysOverrideActive);
      m.override_latched = r.flag(kSysOverrideLatched);
      m.reason = r.enumeration<Reason>(kSysReason);
      m.last_command_age_s = r.physical(kSysCommandAge) / 1000.0;
      stamp(m, r, frame);
      return m;
    }
  }
}

std::size_t catalog_index(std::uint32_t id) {
  for (std::size_t i = 0; i < kCatalog.size(); ++i) {
    if (kCatalog[i].id == id) {
      return i;
    }
  }
  return kCatalog.size();
}

}  // namespace

// ---- Encoding -----------------------------------------------------------------------------------

std::uint8_t frame_crc(const hal::CanFrame& frame) {
  std::uint8_t state = kCrc8Init;
  state = crc8_update(state, static_cast<std::uint8_t>(frame.id & 0xFFU));
  state = crc8_update(state, static_cast<std::uint8_t>((frame.id >> 8U) & 0xFFU));
  for (std::size_t i = 0; i < kCrcByte; ++i) {
    state = crc8_update(state, frame.data[i]);
  }
  return static_cast<std::uint8_t>(state ^ kCrc8XorOut);
}

void seal(hal::CanFrame& frame, std::uint8_t counter_value) {
  put_bits(frame, kCounterStartBit, 4, counter_value & 0x0FU);
  frame.data[kCrcByte] = frame_crc(frame);
}

hal::CanFrame encode(const SteeringCommand& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(SteeringCommand::kId);
  put(f, kSteerCmdEnable, msg.enable);
  put(f, kSteerCmdClear, msg.clear);
  put(f, kSteerCmdAngle, msg.angle_rad);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const DriveCommand& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(DriveCommand::kId);
  put(f, kDriveCmdEnable, msg.enable);
  put(f, kDriveCmdClear, msg.clear);
  put(f, kDriveCmdDirection, msg.direction);
  put(f, kDriveCmdSpeed, msg.speed_mps);
  put(f, kDriveCmdBrake, msg.brake_ratio);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const MastCommand& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(MastCommand::kId);
  put(f, kMastCmdEnable, msg.enable);
  put(f, kMastCmdClear, msg.clear);
  put(f, kMastCmdLiftVelocity, msg.lift_velocity_mps);
  put(f, kMastCmdTiltAngle, msg.tilt_angle_rad);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const ControllerHeartbeat& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(ControllerHeartbeat::kId);
  put(f, kHeartbeatEnable, msg.enable);
  put(f, kHeartbeatClear, msg.clear);
  put(f, kHeartbeatState, msg.state);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const WheelReport& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(WheelReport::kId);
  put(f, kWheelSpeed, msg.speed_mps);
  put_bits(f, kWheelEncoder.start_bit, kWheelEncoder.length, msg.encoder_ticks);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const SteeringReport& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(SteeringReport::kId);
  put(f, kSteerRptAngle, msg.angle_rad);
  put(f, kSteerRptAngleCmd, msg.commanded_angle_rad);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const YawRateReport& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(YawRateReport::kId);
  put(f, kYawRate, msg.yaw_rate_radps);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const MastReport& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(MastReport::kId);
  put(f, kMastRptHeight, msg.height_m);
  put(f, kMastRptTilt, msg.tilt_angle_rad);
  put(f, kMastRptLiftVelocity, msg.lift_velocity_mps);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const SystemState& msg, std::uint8_t counter_value) {
  hal::CanFrame f = blank(SystemState::kId);
  put(f, kSysMode, msg.mode);
  put(f, kSysEstop, msg.estop);
  put(f, kSysOverrideActive, msg.override_active);
  put(f, kSysOverrideLatched, msg.override_latched);
  put(f, kSysReason, msg.reason);
  put(f, kSysCommandAge, msg.last_command_age_s * 1000.0);
  seal(f, counter_value);
  return f;
}

hal::CanFrame encode(const Message& msg, std::uint8_t counter_value) {
  return std::visit([counter_value](const auto& m) { return encode(m, counter_value); }, msg);
}

// ---- Decoding -----------------------------------------------------------------------------------

Result<Message> decode(const hal::CanFrame& frame) {
  const MessageInfo* info = frame.extended ? nullptr : find_message(frame.id);
  if (info == nullptr) {
    return Error{ErrorCode::kNotFound, 0, kUnknownIdText};
  }
  if (frame.len != info->length) {
    return Error{ErrorCode::kMalformed, 0, kWrongLengthText};
  }
  if (frame.data[kCrcByte] != frame_crc(frame)) {
    return Error{ErrorCode::kMalformed, 0, kBadCrcText};
  }
  Reader reader(frame);
  Message msg = decode_known(frame, reader);
  if (!reader.in_range()) {
    return Error{ErrorCode::kMalformed, 0, kOutOfRangeText};
  }
  return msg;
}

DecodeFault decode_fault(const Error& error) {
  // The texts are inline variables: one address program-wide, so identity is the tag.
  if (error.what == kUnknownIdText) {
    return DecodeFault::kUnknownId;
  }
  if (error.what == kWrongLengthText) {
    return DecodeFault::kWrongLength;
  }
  if (error.what == kBadCrcText) {
    return DecodeFault::kBadCrc;
  }
  if (error.what == kOutOfRangeText) {
    return DecodeFault::kOutOfRange;
  }
  return DecodeFault::kNone;
}

const char* to_string(DecodeFault fault) {
  switch (fault) {
    case DecodeFault::kNone:
      return "none";
    case DecodeFault::kUnknownId:
      return "unknown id";
    case DecodeFault::kWrongLength:
      return "wrong length";
    case DecodeFault::kBadCrc:
      return "bad CRC";
    case DecodeFault::kOutOfRange:
      return "out of range";
  }
  return "?";
}

std::uint32_t message_id(const Message& msg) {
  return std::visit([](const auto& m) { return std::decay_t<decltype(m)>::kId; }, msg);
}

std::uint8_t message_counter(const Message& msg) {
  return std::visit([](const auto& m) { return m.counter; }, msg);
}

// ---- Counters -----------------------------------------------------------------------------------

CounterVerdict CounterCheck::check(std::uint8_t counter_value) {
  const auto value = static_cast<std::uint8_t>(counter_value & 0x0FU);
  if (!seen_) {
    seen_ = true;
    last_ = value;
    ++accepted_;
    return CounterVerdict::kFirst;
  }
  if (value == last_) {
    ++repeats_;
    return CounterVerdict::kRepeated;
  }
  const unsigned step = (value - last_) & 0x0FU;  // 1..15
  last_ = value;
  ++accepted_;
  if (step == 1) {
    return CounterVerdict::kNext;
  }
  lost_ += step - 1U;
  return CounterVerdict::kJump;
}

CounterVerdict CounterTracker::check(std::uint32_t id, std::uint8_t counter_value) {
  const std::size_t index = catalog_index(id);
  if (index >= kCatalog.size()) {
    return CounterVerdict::kFirst;
  }
  return checks_[index].check(counter_value);
}

const CounterCheck* CounterTracker::find(std::uint32_t id) const {
  const std::size_t index = catalog_index(id);
  return index < kCatalog.size() ? &checks_[index] : nullptr;
}

void CounterTracker::reset() {
  for (CounterCheck& check : checks_) {
    check.reset();
  }
}

// ---- Catalog ------------------------------------------------------------------------------------

std::span<const MessageInfo> message_catalog() {
  return kCatalog;
}

const MessageInfo* find_message(std::uint32_t id) {
  const std::size_t index = catalog_index(id);
  return index < kCatalog.size() ? &kCatalog[index] : nullptr;
}

// ---- Text ---------------------------------------------------------------------------------------

namespace {

void append(std::string& out, const char* format, auto... args) {
  std::array<char, 96> buffer{};
  const int n = std::snprintf(buffer.data(), buffer.size(), format, args...);
  if (n > 0) {
    out.append(buffer.data(), std::min(static_cast<std::size_t>(n), buffer.size() - 1));
  }
}

int decimals(double scale) {
  int places = 0;
  while (places < 9 && std::fabs(scale - std::round(scale)) > 1e-9) {
    scale *= 10.0;
    ++places;
  }
  return places;
}

}  // namespace

std::string describe(const hal::CanFrame& frame) {
  std::string out;
  append(out, frame.extended ? "0x%08X" : "0x%03X", static_cast<unsigned>(frame.id));
  const MessageInfo* info = frame.extended ? nullptr : find_message(frame.id);
  if (info == nullptr) {
    out += " unknown [";
    out += std::to_string(frame.len);
    out += "]";
    for (std::size_t i = 0; i < std::min<std::size_t>(frame.len, frame.data.size()); ++i) {
      append(out, " %02X", static_cast<unsigned>(frame.data[i]));
    }
    return out;
  }
  out += ' ';
  out += info->name;
  if (frame.len != info->length) {
    append(out, " wrong length %u (expected %u)", static_cast<unsigned>(frame.len),
           static_cast<unsigned>(info->length));
    return out;
  }
  const std::uint64_t word = payload_word(frame);
  bool all_in_range = true;
  for (const SignalInfo& s : info->signals) {
    const std::int64_t raw = get_raw(word, s);
    out += ' ';
    out += s.name;
    out += '=';
    const auto value = std::find_if(s.values.begin(), s.values.end(),
                                    [raw](const ValueName& v) { return v.raw == raw; });
    if (value != s.values.end()) {
      out += value->name;
    } else if (s.name.ends_with("Crc")) {
      append(out, "0x%02X", static_cast<unsigned>(raw));
    } else {
      append(out, "%.*f", decimals(s.scale), static_cast<double>(raw) * s.scale + s.offset);
    }
    if (!s.unit.empty()) {
      out += ' ';
      out += s.unit;
    }
    if (raw < raw_min(s) || raw > raw_max(s) || !named(s, raw)) {
      out += " (out of range)";
      all_in_range = false;
    }
  }
  const std::uint8_t expected = frame_crc(frame);
  if (frame.data[kCrcByte] == expected) {
    out += " crc=ok";
  } else {
    append(out, " crc=BAD (expected 0x%02X)", static_cast<unsigned>(expected));
  }
  if (!all_in_range) {
    out += " range=BAD";
  }
  return out;
}

}  // namespace forklift::vehicle
