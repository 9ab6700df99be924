#include "vehicle/codec.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace forklift::vehicle {
namespace {

using Bytes = std::array<std::uint8_t, 8>;

template <typename T>
T decode_as(const hal::CanFrame& frame) {
  Result<Message> result = decode(frame);
  EXPECT_TRUE(result.ok()) << (result.ok() ? "" : result.error().what);
  if (!result.ok()) {
    return T{};
  }
  EXPECT_TRUE(std::holds_alternative<T>(*result));
  return std::holds_alternative<T>(*result) ? std::get<T>(*result) : T{};
}

DecodeFault fault_of(const hal::CanFrame& frame) {
  Result<Message> result = decode(frame);
  return result.ok() ? DecodeFault::kNone : decode_fault(result.error());
}

void expect_frame(const hal::CanFrame& frame, std::uint32_t id, const Bytes& bytes) {
  EXPECT_EQ(frame.id, id);
  EXPECT_FALSE(frame.extended);
  EXPECT_EQ(frame.len, 8);
  EXPECT_EQ(frame.data, bytes);
}

// ---- Golden frames: bytes worked out from the DBC layout, CRC from an independent implementation.

TEST(CodecGolden, SteeringCommand) {
  SteeringCommand m;
  m.enable = true;
  m.angle_rad = 0.5236;  // raw 5236 = 0x1474
  expect_frame(encode(m, 5), 0x100, {0x01, 0x74, 0x14, 0x00, 0x00, 0x00, 0x05, 0x25});
}

TEST(CodecGolden, DriveCommand) {
  DriveCommand m;
  m.enable = true;
  m.clear = true;
  m.direction = Direction::kReverse;  // bits 2..3 = 2: byte 0 = 0b1011
  m.speed_mps = 1.25;                 // raw 1250 = 0x04E2
  m.brake_ratio = 0.5;                // raw 125 = 0x7D
  expect_frame(encode(m, 15), 0x101, {0x0B, 0xE2, 0x04, 0x7D, 0x00, 0x00, 0x0F, 0x9D});
}

TEST(CodecGolden, MastCommandNegativeValues) {
  MastCommand m;
  m.enable = true;
  m.lift_velocity_mps = -0.25;  // raw -250 = 0xFF06
  m.tilt_angle_rad = -0.0873;   // raw -873 = 0xFC97
  expect_frame(encode(m, 0), 0x102, {0x01, 0x06, 0xFF, 0x97, 0xFC, 0x00, 0x00, 0xB4});
}

TEST(CodecGolden, ControllerHeartbeat) {
  ControllerHeartbeat m;
  m.enable = true;
  m.state = ControllerState::kRunning;  // bits 2..3 = 1
  expect_frame(encode(m, 9), 0x103, {0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x09, 0x4D});
}

TEST(CodecGolden, WheelReport) {
  WheelReport m;
  m.speed_mps = -1.5;  // raw -1500 = 0xFA24
  m.encoder_ticks = 0x12345678;
  expect_frame(encode(m, 1), 0x200, {0x24, 0xFA, 0x78, 0x56, 0x34, 0x12, 0x01, 0x8E});
}

TEST(CodecGolden, SteeringReport) {
  SteeringReport m;
  m.angle_rad = -0.1;           // raw -1000 = 0xFC18
  m.commanded_angle_rad = 0.1;  // raw 1000 = 0x03E8
  expect_frame(encode(m, 2), 0x201, {0x18, 0xFC, 0xE8, 0x03, 0x00, 0x00, 0x02, 0x85});
}

TEST(CodecGolden, YawRateReport) {
  YawRateReport m;
  m.yaw_rate_radps = 0.25;  // raw 2500 = 0x09C4
  expect_frame(encode(m, 3), 0x202, {0xC4, 0x09, 0x00, 0x00, 0x00, 0x00, 0x03, 0x75});
}

TEST(CodecGolden, MastReport) {
  MastReport m;
  m.height_m = 1.234;
  m.tilt_angle_rad = 0.05;
  m.lift_velocity_mps = 0.1;
  expect_frame(encode(m, 4), 0x210, {0xD2, 0x04, 0xF4, 0x01, 0x64, 0x00, 0x04, 0x3C});
}

TEST(CodecGolden, SystemState) {
  SystemState m;
  m.mode = Mode::kActive;
  m.override_active = true;
  m.override_latched = true;
  m.reason = Reason::kNone;
  m.last_command_age_s = 0.012;
  expect_frame(encode(m, 7), 0x220, {0x1A, 0x00, 0x0C, 0x00, 0x00, 0x00, 0x07, 0xBE});

  SystemState fault;
  fault.mode = Mode::kFault;
  fault.estop = true;
  fault.reason = Reason::kEstop;
  fault.last_command_age_s = 1e9;  // saturates at 65535 ms
  expect_frame(encode(fault, 10), 0x220, {0x07, 0x05, 0xFF, 0xFF, 0x00, 0x00, 0x0A, 0xA8});
}

TEST(CodecGolden, CounterUsesLowFourBitsOnly) {
  ControllerHeartbeat m;
  EXPECT_EQ(encode(m, 0x13).data, encode(m, 0x03).data);
}

// ---- Round trips
// ----------------------------------------------------------------------------------

TEST(CodecRoundTrip, SteeringCommand) {
  for (double angle : {-1.6, -0.7854, -0.0001, 0.0, 0.0001, 0.3333, 1.6}) {
    SteeringCommand m;
    m.enable = true;
    m.clear = angle < 0;
    m.angle_rad = angle;
    hal::CanFrame f = encode(m, 11);
    f.stamp_s = 42.5;
    const auto d = decode_as<SteeringCommand>(f);
    EXPECT_TRUE(d.enable);
    EXPECT_EQ(d.clear, angle < 0);
    EXPECT_NEAR(d.angle_rad, angle, 0.00005);
    EXPECT_EQ(d.counter, 11);
    EXPECT_DOUBLE_EQ(d.stamp_s, 42.5);
  }
}

TEST(CodecRoundTrip, DriveCommand) {
  for (Direction dir : {Direction::kNeutral, Direction::kForward, Direction::kReverse}) {
    DriveCommand m;
    m.enable = dir != Direction::kNeutral;
    m.direction = dir;
    m.speed_mps = 2.345;
    m.brake_ratio = 0.2;
    const auto d = decode_as<DriveCommand>(encode(m, 0));
    EXPECT_EQ(d.enable, m.enable);
    EXPECT_FALSE(d.clear);
    EXPECT_EQ(d.direction, dir);
    EXPECT_NEAR(d.speed_mps, 2.345, 0.0005);
    EXPECT_NEAR(d.brake_ratio, 0.2, 0.002);
  }
}

TEST(CodecRoundTrip, MastCommandAndHeartbeat) {
  MastCommand m;
  m.enable = true;
  m.clear = true;
  m.lift_velocity_mps = -0.6;
  m.tilt_angle_rad = 0.1;
  const auto d = decode_as<MastCommand>(encode(m, 15));
  EXPECT_TRUE(d.enable && d.clear);
  EXPECT_NEAR(d.lift_velocity_mps, -0.6, 1e-9);
  EXPECT_NEAR(d.tilt_angle_rad, 0.1, 1e-9);
  EXPECT_EQ(d.counter, 15);

  for (ControllerState s : {ControllerState::kStarting, ControllerState::kRunning,
                            ControllerState::kStopping, ControllerState::kFault}) {
    ControllerHeartbeat h;
    h.clear = true;
    h.state = s;
    const auto hd = decode_as<ControllerHeartbeat>(encode(h, 1));
    EXPECT_FALSE(hd.enable);
    EXPECT_TRUE(hd.clear);
    EXPECT_EQ(hd.state, s);
  }
}

TEST(CodecRoundTrip, FeedbackMessages) {
  WheelReport w;
  w.speed_mps = -9.999;
  w.encoder_ticks = 0xFFFFFFFFU;
  const auto wd = decode_as<WheelReport>(encode(w, 3));
  EXPECT_NEAR(wd.speed_mps, -9.999, 1e-9);
  EXPECT_EQ(wd.encoder_ticks, 0xFFFFFFFFU);

  SteeringReport s;
  s.angle_rad = -1.7;
  s.commanded_angle_rad = -1.6;
  const auto sd = decode_as<SteeringReport>(encode(s, 4));
  EXPECT_NEAR(sd.angle_rad, -1.7, 1e-9);
  EXPECT_NEAR(sd.commanded_angle_rad, -1.6, 1e-9);

  YawRateReport y;
  y.yaw_rate_radps = -3.2;
  EXPECT_NEAR(decode_as<YawRateReport>(encode(y, 5)).yaw_rate_radps, -3.2, 1e-9);

  MastReport mr;
  mr.height_m = 7.999;
  mr.tilt_angle_rad = -0.3;
  mr.lift_velocity_mps = -1.0;
  const auto md = decode_as<MastReport>(encode(mr, 6));
  EXPECT_NEAR(md.height_m, 7.999, 1e-9);
  EXPECT_NEAR(md.tilt_angle_rad, -0.3, 1e-9);
  EXPECT_NEAR(md.lift_velocity_mps, -1.0, 1e-9);
}

TEST(CodecRoundTrip, SystemStateEveryModeAndReason) {
  for (std::uint8_t mode = 0; mode <= 3; ++mode) {
    for (std::uint8_t reason = 0; reason <= kReasonMax; ++reason) {
      SystemState m;
      m.mode = static_cast<Mode>(mode);
      m.reason = static_cast<Reason>(reason);
      m.estop = reason == 5;
      m.override_active = (reason & 1U) != 0;
      m.override_latched = (reason & 2U) != 0;
      m.last_command_age_s = 0.1 * reason;
      const auto d = decode_as<SystemState>(encode(m, reason));
      EXPECT_EQ(d.mode, m.mode);
      EXPECT_EQ(d.reason, m.reason);
      EXPECT_EQ(d.estop, m.estop);
      EXPECT_EQ(d.override_active, m.override_active);
      EXPECT_EQ(d.override_latched, m.override_latched);
      EXPECT_NEAR(d.last_command_age_s, 0.1 * reason, 0.0005);
      EXPECT_EQ(d.counter, reason);
    }
  }
}

TEST(CodecRoundTrip, VariantEncodeMatchesDirectEncodeAndReportsIdAndCounter) {
  MastReport mr;
  mr.height_m = 2.0;
  const Message msg = mr;
  EXPECT_EQ(encode(msg, 9).data, encode(mr, 9).data);
  EXPECT_EQ(message_id(msg), 0x210U);
  Result<Message> decoded = decode(encode(msg, 9));
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(message_counter(*decoded), 9);
  EXPECT_EQ(message_id(*decoded), 0x210U);
}

// ---- Saturation
// -----------------------------------------------------------------------------------

TEST(CodecSaturation, ValuesBeyondTheRangeAreSentAsTheLimit) {
  SteeringCommand s;
  s.angle_rad = 3.0;
  EXPECT_NEAR(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, 1.6, 1e-9);
  s.angle_rad = -100.0;
  EXPECT_NEAR(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, -1.6, 1e-9);
  s.angle_rad = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, 1.6, 1e-9);

  DriveCommand d;
  d.speed_mps = -1.0;  // a magnitude: negative saturates to 0, never wraps to a large raw
  d.brake_ratio = 1.5;
  const auto dd = decode_as<DriveCommand>(encode(d, 0));
  EXPECT_DOUBLE_EQ(dd.speed_mps, 0.0);
  EXPECT_NEAR(dd.brake_ratio, 1.0, 1e-9);
  d.speed_mps = 99.0;
  EXPECT_NEAR(decode_as<DriveCommand>(encode(d, 0)).speed_mps, 5.0, 1e-9);

  MastCommand m;
  m.tilt_angle_rad = 0.5;
  m.lift_velocity_mps = -2.0;
  const auto md = decode_as<MastCommand>(encode(m, 0));
  EXPECT_NEAR(md.tilt_angle_rad, 0.1, 1e-9);
  EXPECT_NEAR(md.lift_velocity_mps, -0.6, 1e-9);

  SystemState st;
  st.last_command_age_s = -1.0;
  EXPECT_DOUBLE_EQ(decode_as<SystemState>(encode(st, 0)).last_command_age_s, 0.0);
}

TEST(CodecSaturation, NanIsSentAsZero) {
  SteeringCommand s;
  s.angle_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(encode(s, 0).data[1], 0x00);
  EXPECT_EQ(encode(s, 0).data[2], 0x00);
  EXPECT_DOUBLE_EQ(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, 0.0);
}

TEST(CodecSaturation, RoundsToTheNearestStep) {
  SteeringCommand s;
  s.angle_rad = 0.12346;  // 1234.6 steps -> 1235
  EXPECT_NEAR(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, 0.1235, 1e-9);
  s.angle_rad = -0.12344;  // -1234.4 -> -1234
  EXPECT_NEAR(decode_as<SteeringCommand>(encode(s, 0)).angle_rad, -0.1234, 1e-9);
}

// ---- Errors
// -----------------------------------------------------------------------------------------

TEST(CodecErrors, EverySingleBitFlipFailsTheCrc) {
  MastReport m;
  m.height_m = 3.21;
  m.tilt_angle_rad = -0.02;
  const hal::CanFrame good = encode(m, 12);
  for (std::size_t byte = 0; byte < 8; ++byte) {
    for (unsigned bit = 0; bit < 8; ++bit) {
      hal::CanFrame bad = good;
      bad.data[byte] = static_cast<std::uint8_t>(bad.data[byte] ^ (1U << bit));
      EXPECT_EQ(fault_of(bad), DecodeFault::kBadCrc) << "byte " << byte << " bit " << bit;
    }
  }
  const Result<Message> r = decode([&] {
    hal::CanFrame bad = good;
    bad.data[0] ^= 0x10;
    return bad;
  }());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kMalformed);
  EXPECT_STREQ(r.error().what, "vehicle: bad CRC");
}

TEST(CodecErrors, SamePayloadOnAnotherIdFailsTheCrc) {
  SteeringCommand s;
  s.enable = true;
  s.angle_rad = 0.3;
  const hal::CanFrame steering = encode(s, 4);
  for (const MessageInfo& info : message_catalog()) {
    if (info.id == steering.id) {
      continue;
    }
    hal::CanFrame replayed = steering;
    replayed.id = info.id;
    EXPECT_EQ(fault_of(replayed), DecodeFault::kBadCrc) << info.name;
  }
}

TEST(CodecErrors, UnknownIdsIncludingExtendedOnes) {
  hal::CanFrame f = encode(ControllerHeartbeat{}, 0);
  f.id = 0x7FF;
  EXPECT_EQ(fault_of(f), DecodeFault::kUnknownId);
  const Result<Message> r = decode(f);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);

  hal::CanFrame ext = encode(ControllerHeartbeat{}, 0);
  ext.extended = true;  // 29-bit 0x00000103 is not the 11-bit 0x103
  EXPECT_EQ(fault_of(ext), DecodeFault::kUnknownId);
}

TEST(CodecErrors, WrongLength) {
  hal::CanFrame f = encode(YawRateReport{}, 0);
  for (const std::uint8_t len : {std::uint8_t{0}, std::uint8_t{1}, std::uint8_t{7}}) {
    f.len = len;
    EXPECT_EQ(fault_of(f), DecodeFault::kWrongLength) << int{len};
  }
}

// Builds a frame whose raw bits are set by hand and sealed with a valid counter and CRC.
hal::CanFrame raw_frame(std::uint32_t id, const Bytes& payload) {
  hal::CanFrame f;
  f.id = id;
  f.len = 8;
  f.data = payload;
  seal(f, 0);
  return f;
}

TEST(CodecErrors, OutOfRangeRawValuesAreRejectedNotClamped) {
  // SteerCmdAngle raw 16001 (0x3E81) > 1.6 rad.
  EXPECT_EQ(fault_of(raw_frame(0x100, {0x01, 0x81, 0x3E, 0, 0, 0, 0, 0})),
            DecodeFault::kOutOfRange);
  // ... and 16000 is the limit itself.
  EXPECT_EQ(fault_of(raw_frame(0x100, {0x01, 0x80, 0x3E, 0, 0, 0, 0, 0})), DecodeFault::kNone);
  // DriveCmdDirection 3 has no name.
  EXPECT_EQ(fault_of(raw_frame(0x101, {0x0C, 0, 0, 0, 0, 0, 0, 0})), DecodeFault::kOutOfRange);
  // DriveCmdBrake raw 251 > 1.0.
  EXPECT_EQ(fault_of(raw_frame(0x101, {0x00, 0, 0, 251, 0, 0, 0, 0})), DecodeFault::kOutOfRange);
  // SysReason 10 has no name.
  EXPECT_EQ(fault_of(raw_frame(0x220, {0x01, 10, 0, 0, 0, 0, 0, 0})), DecodeFault::kOutOfRange);
  // MastRptHeight raw 8001 > 8 m.
  EXPECT_EQ(fault_of(raw_frame(0x210, {0x41, 0x1F, 0, 0, 0, 0, 0, 0})), DecodeFault::kOutOfRange);
  const Result<Message> r = decode(raw_frame(0x202, {0x00, 0x80, 0, 0, 0, 0, 0, 0}));  // -32768
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kMalformed);
  EXPECT_STREQ(r.error().what, "vehicle: signal out of range");
}

TEST(CodecErrors, DecodeFaultIgnoresOtherErrors) {
  EXPECT_EQ(decode_fault(Error{ErrorCode::kMalformed, 0, "bad CRC"}), DecodeFault::kNone);
  EXPECT_STREQ(to_string(DecodeFault::kBadCrc), "bad CRC");
}

// ---- describe()
// --------------------------------------------------------------------------------------

TEST(CodecDescribe, NamesEverySignalWithUnitsAndTheCrcVerdict) {
  DriveCommand d;
  d.enable = true;
  d.direction = Direction::kForward;
  d.speed_mps = 1.5;
  d.brake_ratio = 0.5;
  hal::CanFrame f = encode(d, 6);
  EXPECT_EQ(
      describe(f),
      "0x101 DriveCmd DriveCmdEnable=1 DriveCmdClear=0 DriveCmdDirection=FORWARD "
      "DriveCmdSpeed=1.500 m/s DriveCmdBrake=0.500 DriveCmdCounter=6 DriveCmdCrc=0x" +
          [&] {
            char hex[3];
            std::snprintf(hex, sizeof hex, "%02X", f.data[7]);
            return std::string(hex);
          }() +
          " crc=ok");
  f.data[1] ^= 0x01;
  EXPECT_NE(describe(f).find("crc=BAD"), std::string::npos);
}

TEST(CodecDescribe, SystemStateShowsValueNames) {
  SystemState s;
  s.mode = Mode::kReady;
  s.reason = Reason::kOverrideLatched;
  s.override_latched = true;
  s.last_command_age_s = 0.25;
  const std::string text = describe(encode(s, 1));
  EXPECT_NE(text.find("SysMode=READY"), std::string::npos) << text;
  EXPECT_NE(text.find("SysReason=OVERRIDE_LATCHED"), std::string::npos) << text;
  EXPECT_NE(text.find("SysCommandAge=250 ms"), std::string::npos) << text;
  EXPECT_NE(text.find("crc=ok"), std::string::npos) << text;
}

TEST(CodecDescribe, UnknownIdAndWrongLengthAndOutOfRange) {
  hal::CanFrame f;
  f.id = 0x7A0;
  f.len = 2;
  f.data = {0xDE, 0xAD};
  EXPECT_EQ(describe(f), "0x7A0 unknown [2] DE AD");
  hal::CanFrame s = encode(SteeringCommand{}, 0);
  s.len = 4;
  EXPECT_EQ(describe(s), "0x100 SteeringCmd wrong length 4 (expected 8)");
  const std::string range = describe(raw_frame(0x101, {0x0C, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_NE(range.find("DriveCmdDirection=3 (out of range)"), std::string::npos) << range;
  EXPECT_NE(range.find("range=BAD"), std::string::npos) << range;
}

}  // namespace
}  // namespace forklift::vehicle
