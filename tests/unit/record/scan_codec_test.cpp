#include "record/scan_codec.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "record/frame_file.hpp"

namespace forklift::record {
namespace {

using hokuyo::kMaxEchoes;
using hokuyo::kMaxSteps;
using hokuyo::RangeCode;
using hokuyo::Scan;

// Values that a lossy or value-based copy would change: NaNs with payloads and signs (the
// signalling one included), -0, infinities, a denormal.
constexpr std::uint32_t kAwkwardFloats[] = {0x7FC00000U, 0x7FC00001U, 0xFFC12345U, 0x7F800001U,
                                            0x80000000U, 0x7F800000U, 0xFF800000U, 0x00000001U};

float awkward(std::size_t i) {
  return std::bit_cast<float>(kAwkwardFloats[i % std::size(kAwkwardFloats)]);
}

// Heap: a Scan is about 22 KiB.
std::unique_ptr<Scan> make_scan(std::uint16_t count, bool has_intensity, std::uint8_t echoes) {
  auto scan = std::make_unique<Scan>();
  scan->sensor_id = 0xA1B2C3D4U;
  scan->scan_counter = 0x0102030405060708ULL;
  scan->stamp_s = 1234.5678;
  scan->publish_s = std::bit_cast<double>(0x7FF8000000000123ULL);  // a NaN with a payload
  scan->time_increment_s = 1.0 / 40.0 / 1440.0;
  scan->angle_min_rad = -2.356194490192345;
  scan->angle_increment_rad = 0.004363323129985824;
  scan->range_min_m = 0.023;
  scan->range_max_m = -0.0;
  scan->sensor_timestamp_ms = 0x00FFFFFEU;
  scan->first_step = 7;
  scan->count = count;
  scan->has_intensity = has_intensity;
  scan->echoes = echoes;
  for (std::size_t i = 0; i < count; ++i) {
    scan->ranges_m[i] = i % 5 == 0 ? awkward(i / 5) : 0.5F + 0.01F * static_cast<float>(i);
    scan->codes[i] = static_cast<RangeCode>(i % 6);
    if (has_intensity) {
      scan->intensities[i] = i % 7 == 0 ? awkward(i) : static_cast<float>(i);
    }
    for (std::size_t k = 0; k + 1 < echoes; ++k) {
      scan->extra_echoes_m[i][k] = i % 3 == 0 ? awkward(i + k) : static_cast<float>(i + k) * 0.1F;
    }
  }
  scan->errors = {1, 2, 3, 4, 5, 6, 0xFFFFFFFFFFFFFFFFULL};
  return scan;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
}

// Bit for bit on the first `count` entries and every scalar; the default Scan's values beyond.
void expect_decoded_as(const Scan& in, const Scan& out) {
  EXPECT_EQ(out.sensor_id, in.sensor_id);
  EXPECT_EQ(out.scan_counter, in.scan_counter);
  EXPECT_TRUE(same_bits(out.stamp_s, in.stamp_s));
  EXPECT_TRUE(same_bits(out.publish_s, in.publish_s));
  EXPECT_TRUE(same_bits(out.time_increment_s, in.time_increment_s));
  EXPECT_TRUE(same_bits(out.angle_min_rad, in.angle_min_rad));
  EXPECT_TRUE(same_bits(out.angle_increment_rad, in.angle_increment_rad));
  EXPECT_TRUE(same_bits(out.range_min_m, in.range_min_m));
  EXPECT_TRUE(same_bits(out.range_max_m, in.range_max_m));
  EXPECT_EQ(out.sensor_timestamp_ms, in.sensor_timestamp_ms);
  EXPECT_EQ(out.first_step, in.first_step);
  EXPECT_EQ(out.count, in.count);
  EXPECT_EQ(out.has_intensity, in.has_intensity);
  EXPECT_EQ(out.echoes, in.echoes);
  EXPECT_EQ(std::memcmp(&out.errors, &in.errors, sizeof(in.errors)), 0);  // seven u64, no padding

  const std::size_t n = in.count;
  const Scan blank;
  const auto head_and_tail = [&](const auto& got, const auto& want, const auto& zero, bool stored) {
    const std::size_t entry = sizeof(got[0]);
    const std::size_t kept = stored ? n : 0;
    EXPECT_EQ(std::memcmp(got.data(), want.data(), kept * entry), 0);
    EXPECT_EQ(std::memcmp(got.data() + kept, zero.data() + kept, (got.size() - kept) * entry), 0);
  };
  head_and_tail(out.ranges_m, in.ranges_m, blank.ranges_m, true);
  head_and_tail(out.codes, in.codes, blank.codes, true);
  head_and_tail(out.intensities, in.intensities, blank.intensities, in.has_intensity);
  for (std::size_t i = 0; i < kMaxSteps; ++i) {
    for (std::size_t k = 0; k + 1 < kMaxEchoes; ++k) {
      const bool stored = i < n && k + 1 < in.echoes;
      const float want = stored ? in.extra_echoes_m[i][k] : 0.0F;
      ASSERT_TRUE(same_bits(out.extra_echoes_m[i][k], want)) << "step " << i << " echo " << k;
    }
  }
}

class RecordScanCodecRoundTrip
    : public ::testing::TestWithParam<std::tuple<std::uint16_t, bool, std::uint8_t>> {};

TEST_P(RecordScanCodecRoundTrip, GivesBackEveryBit) {
  const auto [count, has_intensity, echoes] = GetParam();
  const auto in = make_scan(count, has_intensity, echoes);
  std::vector<std::uint8_t> bytes;
  encode_scan(2, *in, bytes);
  EXPECT_EQ(bytes.size(), encoded_scan_size(count, has_intensity, echoes));

  // Decoded over a scan full of other values: nothing of them may survive.
  auto out = make_scan(static_cast<std::uint16_t>(kMaxSteps), true, 3);
  out->sensor_id = 99;
  const auto slot = decode_scan(bytes, *out);
  ASSERT_TRUE(slot.ok()) << slot.error().what;
  EXPECT_EQ(*slot, 2U);
  expect_decoded_as(*in, *out);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, RecordScanCodecRoundTrip,
    ::testing::Combine(::testing::Values(std::uint16_t{0}, std::uint16_t{1}, std::uint16_t{541},
                                         static_cast<std::uint16_t>(kMaxSteps)),
                       ::testing::Bool(),
                       ::testing::Values(std::uint8_t{1}, std::uint8_t{2}, std::uint8_t{3})));

TEST(RecordScanCodec, AFullIntensityScanIs9865BytesAnd9873AsARecord) {
  // 136 header + 1081 * (4 range + 1 code + 4 intensity).
  const auto scan = make_scan(static_cast<std::uint16_t>(kMaxSteps), true, 1);
  std::vector<std::uint8_t> bytes;
  encode_scan(0, *scan, bytes);
  EXPECT_EQ(bytes.size(), 9865U);
  std::vector<std::uint8_t> file;
  append_frame(file, bytes);
  EXPECT_EQ(file.size(), 9873U);
}

TEST(RecordScanCodec, TheHeaderIsTheDocumentedLayout) {
  const auto scan = make_scan(2, true, 2);
  std::vector<std::uint8_t> b;
  encode_scan(5, *scan, b);
  ASSERT_EQ(b.size(), 136U + 2 * (4 + 1 + 4 + 4));
  EXPECT_EQ(b[0], 1);  // version
  EXPECT_EQ(b[1], 5);  // slot
  EXPECT_EQ(b[2], 2);  // echoes
  EXPECT_EQ(b[3], 1);  // flags: has_intensity
  EXPECT_EQ((std::vector<std::uint8_t>(b.begin() + 4, b.begin() + 8)),
            (std::vector<std::uint8_t>{0xD4, 0xC3, 0xB2, 0xA1}));
  EXPECT_EQ(b[8], 0x08);
  EXPECT_EQ(b[15], 0x01);
  std::uint64_t stamp_bits = 0;
  for (int i = 7; i >= 0; --i) {
    stamp_bits = (stamp_bits << 8) | b[16 + static_cast<std::size_t>(i)];
  }
  EXPECT_EQ(std::bit_cast<double>(stamp_bits), 1234.5678);
  EXPECT_EQ(b[72], 0xFE);    // sensor_timestamp_ms
  EXPECT_EQ(b[76], 7);       // first_step
  EXPECT_EQ(b[78], 2);       // count
  EXPECT_EQ(b[80], 1);       // errors.checksum
  EXPECT_EQ(b[128], 0xFF);   // errors.status_errors
  EXPECT_EQ(b[136 + 8], 0);  // codes[0]
  EXPECT_EQ(b[136 + 9], 1);  // codes[1]
}

TEST(RecordScanCodec, AppendsAfterWhatIsThereAndKeepsTheCapacity) {
  const auto scan = make_scan(100, false, 1);
  std::vector<std::uint8_t> out = {0xEE};
  out.reserve(8192);
  const std::size_t capacity = out.capacity();
  encode_scan(1, *scan, out);
  EXPECT_EQ(out[0], 0xEE);
  EXPECT_EQ(out.size(), 1 + encoded_scan_size(100, false, 1));
  out.clear();
  encode_scan(1, *scan, out);
  EXPECT_EQ(out.capacity(), capacity);
  Scan back;
  EXPECT_TRUE(decode_scan(out, back).ok());
}

struct Damage {
  const char* name;
  void (*apply)(std::vector<std::uint8_t>&);
  const char* what;
};

void set_count(std::vector<std::uint8_t>& b, std::uint16_t count) {
  b[78] = static_cast<std::uint8_t>(count);
  b[79] = static_cast<std::uint8_t>(count >> 8);
}

TEST(RecordScanCodec, EachInconsistencyIsMalformedWithItsReasonAndLeavesTheScan) {
  // 10 steps with intensity and 2 echoes: 136 + 10 * 13 = 266 bytes; codes start at 176.
  const Damage cases[] = {
      {"empty", [](auto& b) { b.clear(); }, "scan record shorter than its header"},
      {"header cut", [](auto& b) { b.resize(135); }, "scan record shorter than its header"},
      {"version 2", [](auto& b) { b[0] = 2; }, "unknown scan layout version"},
      {"version 0", [](auto& b) { b[0] = 0; }, "unknown scan layout version"},
      {"echoes 0", [](auto& b) { b[2] = 0; }, "scan echoes outside 1..3"},
      {"echoes 4", [](auto& b) { b[2] = 4; }, "scan echoes outside 1..3"},
      {"flag bit 1", [](auto& b) { b[3] |= 0x02; }, "unknown scan flags"},
      {"flag bit 7", [](auto& b) { b[3] |= 0x80; }, "unknown scan flags"},
      {"count 1082", [](auto& b) { set_count(b, 1082); }, "scan count above kMaxSteps"},
      {"count 65535", [](auto& b) { set_count(b, 65535); }, "scan count above kMaxSteps"},
      {"count 11", [](auto& b) { set_count(b, 11); }, "scan record shorter than its count"},
      {"last byte cut", [](auto& b) { b.pop_back(); }, "scan record shorter than its count"},
      {"echoes 3", [](auto& b) { b[2] = 3; }, "scan record shorter than its count"},
      {"count 9", [](auto& b) { set_count(b, 9); }, "trailing bytes after the scan record"},
      {"one byte more", [](auto& b) { b.push_back(0); }, "trailing bytes after the scan record"},
      {"echoes 1", [](auto& b) { b[2] = 1; }, "trailing bytes after the scan record"},
      {"no intensity", [](auto& b) { b[3] = 0; }, "trailing bytes after the scan record"},
      {"code 6", [](auto& b) { b[176 + 9] = 6; }, "scan range code outside RangeCode"},
      {"code 255", [](auto& b) { b[176] = 255; }, "scan range code outside RangeCode"},
  };
  const auto in = make_scan(10, true, 2);
  std::vector<std::uint8_t> good;
  encode_scan(0, *in, good);
  ASSERT_EQ(good.size(), 266U);
  for (const Damage& d : cases) {
    SCOPED_TRACE(d.name);
    std::vector<std::uint8_t> bytes = good;
    d.apply(bytes);
    auto out = std::make_unique<Scan>();
    out->sensor_id = 77;
    out->ranges_m[0] = 9.0F;
    const auto slot = decode_scan(bytes, *out);
    ASSERT_FALSE(slot.ok());
    EXPECT_EQ(slot.error().code, ErrorCode::kMalformed);
    EXPECT_STREQ(slot.error().what, d.what);
    EXPECT_EQ(out->sensor_id, 77U);
    EXPECT_EQ(out->ranges_m[0], 9.0F);
  }
}

TEST(RecordScanCodec, EveryCutOfAnEncodingIsMalformed) {
  const auto in = make_scan(40, true, 3);
  std::vector<std::uint8_t> good;
  encode_scan(0, *in, good);
  auto out = std::make_unique<Scan>();
  for (std::size_t cut = 0; cut < good.size(); ++cut) {
    const auto slot = decode_scan(std::span(good.data(), cut), *out);
    ASSERT_FALSE(slot.ok()) << cut;
    EXPECT_EQ(slot.error().code, ErrorCode::kMalformed);
  }
}

TEST(RecordScanCodec, AnOutOfBoundsScanIsEncodedClampedNotReadPastItsArrays) {
  auto in = make_scan(static_cast<std::uint16_t>(kMaxSteps), false, 3);
  in->count = 2000;
  in->echoes = 9;
  std::vector<std::uint8_t> bytes;
  encode_scan(0, *in, bytes);
  auto out = std::make_unique<Scan>();
  ASSERT_TRUE(decode_scan(bytes, *out).ok());
  EXPECT_EQ(out->count, kMaxSteps);
  EXPECT_EQ(out->echoes, kMaxEchoes);
  in->echoes = 0;
  bytes.clear();
  encode_scan(0, *in, bytes);
  ASSERT_TRUE(decode_scan(bytes, *out).ok());
  EXPECT_EQ(out->echoes, 1);
}

}  // namespace
}  // namespace forklift::record
