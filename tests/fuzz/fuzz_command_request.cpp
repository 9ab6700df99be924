// libFuzzer target: arbitrary bytes as one request line on forkliftd's command socket, through
// what the server does with it: parse (a JSON error is an error reply), then the request parsers
// of every command. A request either fails with an error the server answers (std::exception) or
// yields a command within the configured limits: a jog or mast lasts (0, max_duration_s], numbers
// are finite, a VOI is finite with a radius in (0, 5] m. Anything else - another exception, a
// crash, undefined behaviour - is a finding.
#include <cmath>
#include <stdexcept>

#include "app/command_parsing.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  nlohmann::json request;
  try {
    request = nlohmann::json::parse(forklift::fuzz::text_of(data, size));
  } catch (const nlohmann::json::exception&) {
    return 0;  // answered "request is not JSON" / "number out of range"
  }
  if (!request.is_object() || !request.contains("cmd") || !request["cmd"].is_string()) return 0;
  // The reply is dumped as the server does: it must not throw on what the request carried.
  (void)request.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  const std::string cmd = request["cmd"].get<std::string>();
  forklift::app::BenchSection bench;
  try {
    if (cmd == "pickup" || cmd == "place" || cmd == "calibrate") {
      const forklift::mission::Directive d =
          forklift::app::mission_directive(request, forklift::geometry::Pose2{1.0, -2.0, 0.5});
      check(std::isfinite(d.voi.x_m) && std::isfinite(d.voi.y_m));
      check(d.voi_radius_m > 0.0 && d.voi_radius_m <= 5.0);
    } else {
      const forklift::control::OperatorCommand c = forklift::app::operator_command(request, bench);
      check(std::isfinite(c.speed_mps) && std::isfinite(c.steer_rad));
      check(std::isfinite(c.lift_mps) && std::isfinite(c.tilt_rad));
      if (cmd == "jog" || cmd == "mast") {
        check(c.duration_s > 0.0 && c.duration_s <= bench.max_duration_s);
      }
    }
  } catch (const std::exception&) {
    // invalid_argument or the JSON library's type_error: an error reply
  }
  return 0;
}
