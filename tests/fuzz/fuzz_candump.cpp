// libFuzzer target: arbitrary text as a candump log (`can check`, `canplayer`'s format): each line
// is a frame or not, and the checker counts whatever frames come.
#include <string_view>

#include "fuzz_common.hpp"
#include "vehicle/candump_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  const std::string text = forklift::fuzz::text_of(data, size);
  forklift::vehicle::StreamChecker checker;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    if (const auto frame = forklift::vehicle::parse_candump_line(
            std::string_view(text).substr(start, end - start))) {
      check(frame->len <= 8);
      check(frame->extended ? frame->id <= 0x1FFFFFFFU : frame->id <= 0x7FFU);
      checker.add(*frame);
    }
    start = end + 1;
  }
  return 0;
}
