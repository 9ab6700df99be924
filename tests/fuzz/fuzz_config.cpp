// libFuzzer target: arbitrary text as forkliftd's configuration. The loader may only answer
// with a Config or a ConfigError naming a line and column; whatever it accepts is within the
// ranges the README states for the safety limits.
#include <cmath>

#include "app/config.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  try {
    const forklift::app::Config c =
        forklift::app::parse_config(forklift::fuzz::text_of(data, size), "fuzz.toml");
    const auto& v = c.vehicle;
    check(std::isfinite(v.max_speed_mps) && v.max_speed_mps > 0.0 && v.max_speed_mps <= 3.0);
    check(v.feedback_timeout_s > 0.01 && v.feedback_timeout_s <= 1.0);
    check(v.state_timeout_s > 0.05 && v.state_timeout_s <= 2.0);
    check(v.stop_decel_mps2 > 0.0 && v.stop_decel_mps2 <= 5.0);
    check(c.bench.default_duration_s <= c.bench.max_duration_s);
    check((c.command_server.mode & ~0660U) == 0);
  } catch (const forklift::app::ConfigError& e) {
    check(e.line() >= 1 && e.column() >= 1);
  }
  return 0;
}
