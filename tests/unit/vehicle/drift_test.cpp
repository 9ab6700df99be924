// The drift test: forklift.dbc is the single definition of the protocol (CONTRACTS.md), the codec
// is a hand-written copy of it. Parse the DBC and hold every message and signal of the codec
// against it, both in its declared tables and in the bits it actually writes and reads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "vehicle/codec.hpp"
#include "vehicle/crc8.hpp"
#include "vehicle/dbc_file.hpp"

namespace forklift::vehicle {
namespace {

const DbcFile& dbc() {
  static const DbcFile file = [] {
    DbcDiagnostic diag;
    Result<DbcFile> parsed = load_dbc(FORKLIFT_DBC_PATH, &diag);
    if (!parsed.ok()) {
      ADD_FAILURE() << FORKLIFT_DBC_PATH << ":" << diag.line << ": " << diag.message;
      return DbcFile{};
    }
    return std::move(parsed).value();
  }();
  return file;
}

const char* node_name(Node node) {
  return node == Node::kForkliftd ? "FORKLIFTD" : "TRUCK";
}

bool is_counter_or_crc(std::string_view name) {
  return name.ends_with("Counter") || name.ends_with("Crc");
}

// How each DBC signal maps onto the message structs, in the DBC's units: `encode_with(v)` builds a
// frame with that signal at physical value v (everything else at a fixed baseline); `read(msg)`
// gives the signal's physical value back from a decoded message.
struct Probe {
  std::string_view signal;
  std::function<hal::CanFrame(double)> encode_with;
  std::function<double(const Message&)> read;
  bool continuous;  // false: flags and enums, which cannot be given a value outside the range
};

template <typename T>
const T& as(const Message& m) {
  return std::get<T>(m);
}

template <typename T, typename Set>
std::function<hal::CanFrame(double)> with(Set set) {
  return [set](double v) {
    T msg;
    set(msg, v);
    return encode(msg, 0);
  };
}

const std::vector<Probe>& probes() {
  using SC = SteeringCommand;
  using DC = DriveCommand;
  using MC = MastCommand;
  using HB = ControllerHeartbeat;
  using WR = WheelReport;
  using SR = SteeringReport;
  using YR = YawRateReport;
  using MR = MastReport;
  using SS = SystemState;
  static const std::vector<Probe> table{
      {"SteerCmdEnable", with<SC>([](SC& m, double v) { m.enable = v != 0; }),
       [](const Message& m) { return as<SC>(m).enable ? 1.0 : 0.0; }, false},
      {"SteerCmdClear", with<SC>([](SC& m, double v) { m.clear = v != 0; }),
       [](const Message& m) { return as<SC>(m).clear ? 1.0 : 0.0; }, false},
      {"SteerCmdAngle", with<SC>([](SC& m, double v) { m.angle_rad = v; }),
       [](const Message& m) { return as<SC>(m).angle_rad; }, true},
      {"DriveCmdEnable", with<DC>([](DC& m, double v) { m.enable = v != 0; }),
       [](const Message& m) { return as<DC>(m).enable ? 1.0 : 0.0; }, false},
      {"DriveCmdClear", with<DC>([](DC& m, double v) { m.clear = v != 0; }),
       [](const Message& m) { return as<DC>(m).clear ? 1.0 : 0.0; }, false},
      {"DriveCmdDirection",
       with<DC>([](DC& m, double v) { m.direction = static_cast<Direction>(std::lround(v)); }),
       [](const Message& m) { return static_cast<double>(as<DC>(m).direction); }, false},
      {"DriveCmdSpeed", with<DC>([](DC& m, double v) { m.speed_mps = v; }),
       [](const Message& m) { return as<DC>(m).speed_mps; }, true},
      {"DriveCmdBrake", with<DC>([](DC& m, double v) { m.brake_ratio = v; }),
       [](const Message& m) { return as<DC>(m).brake_ratio; }, true},
      {"MastCmdEnable", with<MC>([](MC& m, double v) { m.enable = v != 0; }),
       [](const Message& m) { return as<MC>(m).enable ? 1.0 : 0.0; }, false},
      {"MastCmdClear", with<MC>([](MC& m, double v) { m.clear = v != 0; }),
       [](const Message& m) { return as<MC>(m).clear ? 1.0 : 0.0; }, false},
      {"MastCmdLiftVelocity", with<MC>([](MC& m, double v) { m.lift_velocity_mps = v; }),
       [](const Message& m) { return as<MC>(m).lift_velocity_mps; }, true},
      {"MastCmdTiltAngle", with<MC>([](MC& m, double v) { m.tilt_angle_rad = v; }),
       [](const Message& m) { return as<MC>(m).tilt_angle_rad; }, true},
      {"HeartbeatEnable", with<HB>([](HB& m, double v) { m.enable = v != 0; }),
       [](const Message& m) { return as<HB>(m).enable ? 1.0 : 0.0; }, false},
      {"HeartbeatClear", with<HB>([](HB& m, double v) { m.clear = v != 0; }),
       [](const Message& m) { return as<HB>(m).clear ? 1.0 : 0.0; }, false},
      {"HeartbeatState",
       with<HB>([](HB& m, double v) { m.state = static_cast<ControllerState>(std::lround(v)); }),
       [](const Message& m) { return static_cast<double>(as<HB>(m).state); }, false},
      {"WheelSpeed", with<WR>([](WR& m, double v) { m.speed_mps = v; }),
       [](const Message& m) { return as<WR>(m).speed_mps; }, true},
      {"WheelEncoder", with<WR>([](WR& m, double v) {
         m.encoder_ticks = static_cast<std::uint32_t>(std::llround(v));
       }),
       [](const Message& m) { return static_cast<double>(as<WR>(m).encoder_ticks); }, false},
      {"SteerRptAngle", with<SR>([](SR& m, double v) { m.angle_rad = v; }),
       [](const Message& m) { return as<SR>(m).angle_rad; }, true},
      {"SteerRptAngleCmd", with<SR>([](SR& m, double v) { m.commanded_angle_rad = v; }),
       [](const Message& m) { return as<SR>(m).commanded_angle_rad; }, true},
      {"YawRate", with<YR>([](YR& m, double v) { m.yaw_rate_radps = v; }),
       [](const Message& m) { return as<YR>(m).yaw_rate_radps; }, true},
      {"MastRptHeight", with<MR>([](MR& m, double v) { m.height_m = v; }),
       [](const Message& m) { return as<MR>(m).height_m; }, true},
      {"MastRptTilt", with<MR>([](MR& m, double v) { m.tilt_angle_rad = v; }),
       [](const Message& m) { return as<MR>(m).tilt_angle_rad; }, true},
      {"MastRptLiftVelocity", with<MR>([](MR& m, double v) { m.lift_velocity_mps = v; }),
       [](const Message& m) { return as<MR>(m).lift_velocity_mps; }, true},
      {"SysMode", with<SS>([](SS& m, double v) { m.mode = static_cast<Mode>(std::lround(v)); }),
       [](const Message& m) { return static_cast<double>(as<SS>(m).mode); }, false},
      {"SysEstop", with<SS>([](SS& m, double v) { m.estop = v != 0; }),
       [](const Message& m) { return as<SS>(m).estop ? 1.0 : 0.0; }, false},
      {"SysOverrideActive", with<SS>([](SS& m, double v) { m.override_active = v != 0; }),
       [](const Message& m) { return as<SS>(m).override_active ? 1.0 : 0.0; }, false},
      {"SysOverrideLatched", with<SS>([](SS& m, double v) { m.override_latched = v != 0; }),
       [](const Message& m) { return as<SS>(m).override_latched ? 1.0 : 0.0; }, false},
      {"SysReason",
       with<SS>([](SS& m, double v) { m.reason = static_cast<Reason>(std::lround(v)); }),
       [](const Message& m) { return static_cast<double>(as<SS>(m).reason); }, false},
      // The struct holds seconds, the DBC milliseconds.
      {"SysCommandAge", with<SS>([](SS& m, double v) { m.last_command_age_s = v / 1000.0; }),
       [](const Message& m) { return as<SS>(m).last_command_age_s * 1000.0; }, true},
  };
  return table;
}

struct Located {
  const DbcMessage* message = nullptr;
  const DbcSignal* signal = nullptr;
};

Located locate(std::string_view signal_name) {
  for (const DbcMessage& m : dbc().messages) {
    if (const DbcSignal* s = m.find_signal(signal_name)) {
      return {&m, s};
    }
  }
  return {};
}

// Physical values to try for a signal: every value of a small discrete range, else the limits, zero
// (when inside), and two points that are not on a round step.
std::vector<double> sample_values(const DbcSignal& s) {
  const double steps = (s.max - s.min) / s.scale;
  std::vector<double> values;
  if (s.scale == 1.0 && steps <= 16) {
    for (double v = s.min; v <= s.max; v += 1.0) {
      values.push_back(v);
    }
    return values;
  }
  values = {s.min, s.max, s.min + 0.37 * (s.max - s.min), s.min + 0.731 * (s.max - s.min)};
  if (s.min < 0 && s.max > 0) {
    values.push_back(0.0);
  }
  return values;
}

// The DBC's CRC definition, computed here from the comment's wording rather than by the codec.
std::uint8_t documented_crc(std::uint32_t id, const std::array<std::uint8_t, 8>& data) {
  std::array<std::uint8_t, 9> input{};
  input[0] = static_cast<std::uint8_t>(id & 0xFFU);
  input[1] = static_cast<std::uint8_t>((id >> 8U) & 0xFFU);
  std::copy(data.begin(), data.begin() + 7, input.begin() + 2);
  return crc8_sae_j1850_bitwise(input);
}

TEST(Drift, TheDbcParsesAndNamesBothNodes) {
  ASSERT_FALSE(dbc().messages.empty());
  EXPECT_EQ(dbc().nodes, (std::vector<std::string>{"FORKLIFTD", "TRUCK"}));
  EXPECT_NE(dbc().comment.find("CRC-8 SAE J1850"), std::string::npos);
  EXPECT_NE(
      dbc().comment.find("id AND 0xFF, (id SHIFT RIGHT 8) AND 0xFF, data byte 0 .. data byte 6"),
      std::string::npos);
}

TEST(Drift, EveryCatalogMessageMatchesItsDbcMessage) {
  for (const MessageInfo& info : message_catalog()) {
    SCOPED_TRACE(std::string(info.name));
    const DbcMessage* m = dbc().find_message(info.id);
    ASSERT_NE(m, nullptr) << "no BO_ " << info.id;
    EXPECT_FALSE(m->extended);
    EXPECT_LE(m->id, 0x7FFU);
    EXPECT_EQ(m->name, info.name);
    EXPECT_EQ(m->length, info.length);
    EXPECT_EQ(m->sender, node_name(info.sender));
    ASSERT_TRUE(m->cycle_ms.has_value());
    EXPECT_EQ(*m->cycle_ms, info.cycle_ms);
    EXPECT_FALSE(m->comment.empty());
    ASSERT_EQ(m->signals.size(), info.signals.size());
    for (const SignalInfo& si : info.signals) {
      SCOPED_TRACE(std::string(si.name));
      const DbcSignal* s = m->find_signal(si.name);
      ASSERT_NE(s, nullptr);
      EXPECT_TRUE(s->little_endian);
      EXPECT_TRUE(s->multiplex.empty());
      EXPECT_EQ(s->start_bit, si.start_bit);
      EXPECT_EQ(s->length, si.length);
      EXPECT_EQ(s->is_signed, si.is_signed);
      EXPECT_DOUBLE_EQ(s->scale, si.scale);
      EXPECT_DOUBLE_EQ(s->offset, si.offset);
      EXPECT_DOUBLE_EQ(s->min, si.min);
      EXPECT_DOUBLE_EQ(s->max, si.max);
      EXPECT_EQ(s->unit, si.unit);
      EXPECT_FALSE(s->comment.empty());
      EXPECT_EQ(s->receivers,
                std::vector<std::string>{
                    node_name(info.sender == Node::kForkliftd ? Node::kTruck : Node::kForkliftd)});
      ASSERT_EQ(s->values.size(), si.values.size());
      for (std::size_t i = 0; i < si.values.size(); ++i) {
        EXPECT_EQ(s->values[i].first, si.values[i].raw);
        EXPECT_EQ(s->values[i].second, si.values[i].name);
      }
    }
    // Counter and CRC where the codec puts them.
    const DbcSignal* counter = nullptr;
    const DbcSignal* crc = nullptr;
    for (const DbcSignal& s : m->signals) {
      if (s.name.ends_with("Counter")) counter = &s;
      if (s.name.ends_with("Crc")) crc = &s;
    }
    ASSERT_NE(counter, nullptr);
    ASSERT_NE(crc, nullptr);
    EXPECT_EQ(counter->start_bit, kCounterStartBit);
    EXPECT_EQ(counter->length, 4U);
    EXPECT_EQ(crc->start_bit, kCrcByte * 8U);
    EXPECT_EQ(crc->length, 8U);
  }
}

TEST(Drift, EveryDbcMessageHasACodecAndViceVersa) {
  for (const DbcMessage& m : dbc().messages) {
    const MessageInfo* info = find_message(m.id);
    ASSERT_NE(info, nullptr) << m.name << " has no codec";
    // A frame of that id decodes to a message of that id.
    hal::CanFrame f;
    f.id = m.id;
    f.len = static_cast<std::uint8_t>(m.length);
    f.data = {};
    seal(f, 3);
    if (m.id == SystemState::kId) {
      f.data[0] = 1;  // SystemState's all-zero payload is valid too; exercise a non-zero one
      seal(f, 3);
    }
    Result<Message> decoded = decode(f);
    ASSERT_TRUE(decoded.ok()) << m.name << ": " << decoded.error().what;
    EXPECT_EQ(message_id(*decoded), m.id);
    EXPECT_EQ(message_counter(*decoded), 3);
  }
  EXPECT_EQ(message_catalog().size(), dbc().messages.size());
  // Every alternative of the Message variant encodes to a DBC message.
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (
        [&] {
          const Message msg{std::in_place_index<I>};
          const hal::CanFrame f = encode(msg, 0);
          const DbcMessage* m = dbc().find_message(f.id);
          ASSERT_NE(m, nullptr) << "variant alternative " << I << " id " << f.id;
          EXPECT_EQ(f.len, m->length);
          EXPECT_EQ(find_message(f.id)->name, m->name);
        }(),
        ...);
  }
  (std::make_index_sequence<std::variant_size_v<Message>>{});
}

TEST(Drift, EveryDbcSignalHasAProbeAndViceVersa) {
  std::set<std::string> probed;
  for (const Probe& p : probes()) {
    EXPECT_TRUE(probed.insert(std::string(p.signal)).second) << p.signal << " probed twice";
    EXPECT_NE(locate(p.signal).signal, nullptr) << p.signal << " is not in the DBC";
  }
  for (const DbcMessage& m : dbc().messages) {
    for (const DbcSignal& s : m.signals) {
      if (!is_counter_or_crc(s.name)) {
        EXPECT_EQ(probed.count(s.name), 1U) << m.name << "." << s.name << " has no probe";
      }
    }
  }
}

TEST(Drift, CodecEncodingAgreesWithTheDbcBits) {
  for (const Probe& p : probes()) {
    SCOPED_TRACE(std::string(p.signal));
    const Located at = locate(p.signal);
    ASSERT_NE(at.signal, nullptr);
    const DbcSignal& s = *at.signal;
    const std::vector<double> values = sample_values(s);
    const hal::CanFrame baseline = p.encode_with(values.front());
    for (const double v : values) {
      const hal::CanFrame f = p.encode_with(v);
      ASSERT_EQ(f.id, at.message->id);
      ASSERT_EQ(f.len, at.message->length);
      Result<std::int64_t> raw = dbc_extract_raw(s, f.data);
      ASSERT_TRUE(raw.ok());
      EXPECT_NEAR(dbc_physical(s, *raw), v, s.scale / 2 + 1e-9) << "value " << v;
      // Nothing outside the signal's bits (and the CRC byte) changes with its value.
      for (std::uint32_t bit = 0; bit < kCrcByte * 8U; ++bit) {
        if (bit >= s.start_bit && bit < s.start_bit + s.length) {
          continue;
        }
        const bool before = ((baseline.data[bit / 8] >> (bit % 8)) & 1U) != 0;
        const bool after = ((f.data[bit / 8] >> (bit % 8)) & 1U) != 0;
        EXPECT_EQ(before, after) << "value " << v << " changed bit " << bit;
      }
      EXPECT_EQ(f.data[kCrcByte], documented_crc(f.id, f.data));
    }
    if (p.continuous) {
      const double span = s.max - s.min;
      Result<std::int64_t> above = dbc_extract_raw(s, p.encode_with(s.max + span).data);
      Result<std::int64_t> below = dbc_extract_raw(s, p.encode_with(s.min - span).data);
      ASSERT_TRUE(above.ok() && below.ok());
      EXPECT_NEAR(dbc_physical(s, *above), s.max, s.scale / 2);
      EXPECT_NEAR(dbc_physical(s, *below), s.min, s.scale / 2);
    }
  }
}

TEST(Drift, CodecDecodingAgreesWithTheDbcBits) {
  for (const Probe& p : probes()) {
    SCOPED_TRACE(std::string(p.signal));
    const Located at = locate(p.signal);
    ASSERT_NE(at.signal, nullptr);
    const DbcSignal& s = *at.signal;
    for (const double v : sample_values(s)) {
      // Start from a valid frame of the message, write the raw value the DBC's way, seal it the
      // documented way.
      hal::CanFrame f = p.encode_with(sample_values(s).front());
      const auto raw = static_cast<std::int64_t>(std::llround((v - s.offset) / s.scale));
      ASSERT_TRUE(dbc_insert_raw(s, raw, f.data).ok());
      for (const DbcSignal& other : at.message->signals) {
        if (other.name.ends_with("Counter")) {
          ASSERT_TRUE(dbc_insert_raw(other, 9, f.data).ok());
        }
      }
      f.data[kCrcByte] = documented_crc(f.id, f.data);
      Result<Message> decoded = decode(f);
      ASSERT_TRUE(decoded.ok()) << "value " << v << ": " << decoded.error().what;
      EXPECT_NEAR(p.read(*decoded), dbc_physical(s, raw), 1e-9) << "value " << v;
      EXPECT_EQ(message_counter(*decoded), 9);
    }
    if (s.length < 32) {
      // One raw step past the DBC's limits is rejected, when the field can hold it.
      const std::int64_t raw_max = std::llround((s.max - s.offset) / s.scale);
      const std::int64_t raw_min = std::llround((s.min - s.offset) / s.scale);
      const std::int64_t field_max =
          s.is_signed ? (std::int64_t{1} << (s.length - 1)) - 1 : (std::int64_t{1} << s.length) - 1;
      const std::int64_t field_min = s.is_signed ? -(std::int64_t{1} << (s.length - 1)) : 0;
      for (const std::int64_t beyond : {raw_max + 1, raw_min - 1}) {
        if (beyond > field_max || beyond < field_min) {
          continue;
        }
        hal::CanFrame f = p.encode_with(sample_values(s).front());
        ASSERT_TRUE(dbc_insert_raw(s, beyond, f.data).ok());
        f.data[kCrcByte] = documented_crc(f.id, f.data);
        Result<Message> decoded = decode(f);
        ASSERT_FALSE(decoded.ok()) << "raw " << beyond << " accepted";
        EXPECT_EQ(decode_fault(decoded.error()), DecodeFault::kOutOfRange);
      }
    }
  }
}

}  // namespace
}  // namespace forklift::vehicle
