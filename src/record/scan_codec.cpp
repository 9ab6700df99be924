#include "record/scan_codec.hpp"

#include <algorithm>
#include <bit>
#include <cassert>

namespace forklift::record {
namespace {

constexpr std::uint8_t kFlagHasIntensity = 0x01;
constexpr std::size_t kCountOffset = 78;  // of the u16 count, in the header comment's table

// Little-endian by shifts, so the bytes are the same on any host.
class ByteWriter {
 public:
  explicit ByteWriter(std::uint8_t* at) : at_(at) {}
  template <class U>
  void put(U v) {
    for (std::size_t i = 0; i < sizeof(U); ++i) {
      *at_++ = static_cast<std::uint8_t>(v >> (8 * i));
    }
  }
  void put_f32(float v) { put(std::bit_cast<std::uint32_t>(v)); }
  void put_f64(double v) { put(std::bit_cast<std::uint64_t>(v)); }
  [[nodiscard]] const std::uint8_t* position() const { return at_; }

 private:
  std::uint8_t* at_;
};

// Reads what decode_scan() has already checked is there.
class ByteReader {
 public:
  explicit ByteReader(const std::uint8_t* at) : at_(at) {}
  template <class U>
  U get() {
    U v = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) {
      v |= static_cast<U>(static_cast<U>(*at_++) << (8 * i));
    }
    return v;
  }
  float get_f32() { return std::bit_cast<float>(get<std::uint32_t>()); }
  double get_f64() { return std::bit_cast<double>(get<std::uint64_t>()); }

 private:
  const std::uint8_t* at_;
};

Error malformed(const char* what) {
  return Error{ErrorCode::kMalformed, 0, what};
}

}  // namespace

std::size_t encoded_scan_size(std::size_t count, bool has_intensity, std::size_t echoes) {
  const std::size_t per_step = 4 + 1 + (has_intensity ? 4 : 0) + 4 * (echoes - 1);
  return kScanHeaderBytes + count * per_step;
}

void encode_scan(std::size_t slot, const hokuyo::Scan& scan, std::vector<std::uint8_t>& out) {
  assert(slot <= 0xFF);
  const std::size_t count = std::min<std::size_t>(scan.count, hokuyo::kMaxSteps);
  const std::size_t echoes = std::clamp<std::size_t>(scan.echoes, 1, hokuyo::kMaxEchoes);
  const std::size_t at = out.size();
  const std::size_t size = encoded_scan_size(count, scan.has_intensity, echoes);
  out.resize(at + size);

  ByteWriter w(out.data() + at);
  w.put(kScanLayoutVersion);
  w.put(static_cast<std::uint8_t>(slot));
  w.put(static_cast<std::uint8_t>(echoes));
  w.put(static_cast<std::uint8_t>(scan.has_intensity ? kFlagHasIntensity : 0));
  w.put(scan.sensor_id);
  w.put(scan.scan_counter);
  for (const double v : {scan.stamp_s, scan.publish_s, scan.time_increment_s, scan.angle_min_rad,
                         scan.angle_increment_rad, scan.range_min_m, scan.range_max_m}) {
    w.put_f64(v);
  }
  w.put(scan.sensor_timestamp_ms);
  w.put(scan.first_step);
  assert(w.position() == out.data() + at + kCountOffset);
  w.put(static_cast<std::uint16_t>(count));
  const hokuyo::ScanErrorCounters& e = scan.errors;
  for (const std::uint64_t v :
       {e.checksum, e.malformed, e.dropped, e.resyncs, e.timeouts, e.reconnects, e.status_errors}) {
    w.put(v);
  }
  assert(w.position() == out.data() + at + kScanHeaderBytes);

  for (std::size_t i = 0; i < count; ++i) {
    w.put_f32(scan.ranges_m[i]);
  }
  for (std::size_t i = 0; i < count; ++i) {
    w.put(static_cast<std::uint8_t>(scan.codes[i]));
  }
  if (scan.has_intensity) {
    for (std::size_t i = 0; i < count; ++i) {
      w.put_f32(scan.intensities[i]);
    }
  }
  for (std::size_t i = 0; i < count; ++i) {
    for (std::size_t k = 0; k + 1 < echoes; ++k) {
      w.put_f32(scan.extra_echoes_m[i][k]);
    }
  }
  assert(w.position() == out.data() + at + size);
}

Result<std::size_t> decode_scan(std::span<const std::uint8_t> bytes, hokuyo::Scan& scan) {
  if (bytes.size() < kScanHeaderBytes) {
    return malformed("scan record shorter than its header");
  }
  ByteReader r(bytes.data());
  if (r.get<std::uint8_t>() != kScanLayoutVersion) {
    return malformed("unknown scan layout version");
  }
  const auto slot = r.get<std::uint8_t>();
  const auto echoes = r.get<std::uint8_t>();
  const auto flags = r.get<std::uint8_t>();
  if (echoes == 0 || echoes > hokuyo::kMaxEchoes) {
    return malformed("scan echoes outside 1..3");
  }
  if ((flags & ~kFlagHasIntensity) != 0) {
    return malformed("unknown scan flags");
  }
  const bool has_intensity = (flags & kFlagHasIntensity) != 0;

  // count sits at a fixed offset: read it first so nothing is written before the size is known.
  const std::size_t count = ByteReader(bytes.data() + kCountOffset).get<std::uint16_t>();
  if (count > hokuyo::kMaxSteps) {
    return malformed("scan count above kMaxSteps");
  }
  const std::size_t size = encoded_scan_size(count, has_intensity, echoes);
  if (bytes.size() < size) {
    return malformed("scan record shorter than its count");
  }
  if (bytes.size() > size) {
    return malformed("trailing bytes after the scan record");
  }
  const std::uint8_t* const codes = bytes.data() + kScanHeaderBytes + 4 * count;
  if (std::any_of(codes, codes + count, [](std::uint8_t c) {
        return c > static_cast<std::uint8_t>(hokuyo::RangeCode::kOther);
      })) {
    return malformed("scan range code outside RangeCode");
  }

  scan.echoes = echoes;
  scan.has_intensity = has_intensity;
  scan.sensor_id = r.get<std::uint32_t>();
  scan.scan_counter = r.get<std::uint64_t>();
  for (double* v : {&scan.stamp_s, &scan.publish_s, &scan.time_increment_s, &scan.angle_min_rad,
                    &scan.angle_increment_rad, &scan.range_min_m, &scan.range_max_m}) {
    *v = r.get_f64();
  }
  scan.sensor_timestamp_ms = r.get<std::uint32_t>();
  scan.first_step = r.get<std::uint16_t>();
  scan.count = r.get<std::uint16_t>();
  hokuyo::ScanErrorCounters& e = scan.errors;
  for (std::uint64_t* v : {&e.checksum, &e.malformed, &e.dropped, &e.resyncs, &e.timeouts,
                           &e.reconnects, &e.status_errors}) {
    *v = r.get<std::uint64_t>();
  }

  scan.ranges_m.fill(0.0F);
  scan.codes.fill(hokuyo::RangeCode::kValid);
  scan.intensities.fill(0.0F);
  scan.extra_echoes_m.fill({});
  for (std::size_t i = 0; i < count; ++i) {
    scan.ranges_m[i] = r.get_f32();
  }
  for (std::size_t i = 0; i < count; ++i) {
    scan.codes[i] = static_cast<hokuyo::RangeCode>(r.get<std::uint8_t>());
  }
  if (has_intensity) {
    for (std::size_t i = 0; i < count; ++i) {
      scan.intensities[i] = r.get_f32();
    }
  }
  for (std::size_t i = 0; i < count; ++i) {
    for (std::size_t k = 0; k + 1 < echoes; ++k) {
      scan.extra_echoes_m[i][k] = r.get_f32();
    }
  }
  return std::size_t{slot};
}

}  // namespace forklift::record
