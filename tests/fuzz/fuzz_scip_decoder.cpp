// libFuzzer target: arbitrary bytes into the SCIP 2.0 decoder. The first byte picks the decoder's
// range limits and whether it decodes into a Scan; every event's accessors are read so that a
// view into a stale buffer would show up under ASan. Invariants are checked with __builtin_trap.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "hokuyo/scip_decoder.hpp"

namespace {

using forklift::hokuyo::Scan;
using forklift::hokuyo::scip::Decoder;
using forklift::hokuyo::scip::Event;

void check(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::unique_ptr<Scan> scan = std::make_unique<Scan>();
  if (size == 0) return 0;
  Decoder decoder;
  const std::uint8_t mode = data[0];
  decoder.set_scan_target((mode & 1U) != 0 ? scan.get() : nullptr);
  decoder.set_range_limits((mode & 2U) != 0 ? 23 : 0, (mode & 4U) != 0 ? 60000 : 0xffffffU);
  std::size_t sink = 0;
  for (std::size_t i = 1; i < size; ++i) {
    const Event e = decoder.feed(data[i]);
    switch (e) {
      case Event::kEcho:
        check(decoder.echo().text.size() >= 2);
        sink += static_cast<unsigned char>(decoder.echo().text.back()) + decoder.echo().tag.size();
        break;
      case Event::kParameter:
        check(!decoder.key().empty());
        sink += decoder.key().size() + decoder.value().size();
        if (!decoder.value().empty()) sink += static_cast<unsigned char>(decoder.value()[0]);
        break;
      case Event::kTimestamp:
        check(decoder.timestamp() < (1U << 24));
        break;
      case Event::kScan:
        if ((mode & 1U) != 0) {
          check(scan->count > 0 && scan->count <= forklift::hokuyo::kMaxSteps);
          for (std::size_t s = 0; s < scan->count; ++s) {
            check(scan->valid(s) == (scan->codes[s] == forklift::hokuyo::RangeCode::kValid));
          }
        }
        break;
      case Event::kStatus:
        sink += decoder.status_code().size();
        break;
      default:
        break;
    }
  }
  const auto& c = decoder.counters();
  check(c.bytes == size - 1);
  check(c.scans + c.scans_dropped <= c.replies + 1);
  return sink == static_cast<std::size_t>(-1) ? 1 : 0;
}
