// libFuzzer target: arbitrary text as one line of a scan file (CONTRACTS.md). Accepted lines hold
// only ranges a LIDAR can report and a VOI the flags would accept; a refused one says why.
#include <cmath>

#include "fuzz_common.hpp"
#include "perception/scan_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  std::string error;
  const auto rec =
      forklift::perception::parse_scan_line(forklift::fuzz::text_of(data, size), error);
  if (!rec) {
    check(!error.empty());
    return 0;
  }
  const forklift::hokuyo::Scan& s = *rec->scan;
  check(s.count <= forklift::hokuyo::kMaxSteps);
  for (std::size_t i = 0; i < s.count; ++i) {
    if (s.valid(i)) check(std::isfinite(s.ranges_m[i]) && s.ranges_m[i] >= 0.0F);
  }
  if (rec->voi) check(!forklift::perception::voi_error(*rec->voi));
  // What was read writes back and reads again.
  const std::string line = forklift::perception::scan_to_json_line(s, rec->frame, rec->voi);
  std::string again;
  check(forklift::perception::parse_scan_line(line, again).has_value());
  return 0;
}
