// libFuzzer target: arbitrary bytes as up to four request lines on forkliftd's command socket,
// answered as the daemon answers them and played into the truck. Each line is parsed as the server
// parses it (a JSON error is an error reply) and dispatched through dispatch_control_request, the
// daemon's own handler, into a control loop that drives the simulated truck over the fake CAN bus
// in lock-step on virtual time (as tests/integration/lockstep_test.cpp does). Between lines, and
// after the last, the world runs on; on every cycle the command frames the safety supervisor let
// out, and the truck itself, must stay within the configured limits: speed, acceleration, steering
// angle and rate, lift rate, tilt range. A request either fails with an error the server answers
// (std::exception) or moves the truck within them; anything else - another exception, a crash,
// undefined behaviour, a limit passed - is a finding.
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string_view>

#include "app/command_dispatch.hpp"
#include "app/control_loop.hpp"
#include "core/event_log.hpp"
#include "fuzz_common.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/vehicle_link.hpp"

namespace {

using forklift::fuzz::check;
namespace app = forklift::app;
namespace safety = forklift::safety;
namespace vehicle = forklift::vehicle;

constexpr std::size_t kMaxLines = 4;
constexpr double kTruckDtS = 0.005;  // the truck steps at 200 Hz, the loop at 100 Hz
constexpr double kLoopDtS = 0.01;
constexpr double kSettleS = 1.0;      // engaged and standing before the first request
constexpr double kPerLineS = 1.0;     // the world runs this long after each request
constexpr double kTailS = 2.0;        // and this long after the last
constexpr double kResolution = 1e-3;  // of the DBC signals (speed, lift), and float noise

// The daemon's configuration as forkliftd would load it from its defaults.
struct Rig {
  Rig()
      : bus(clock, forklift::hal::FakeCanBusOptions{.max_endpoints = 2, .seed = 7}),
        daemon_ep(bus.connect("forkliftd")),
        truck_ep(bus.connect("truck")),
        truck(*truck_ep, forklift::sim::SimTruckConfig{.seed = 3}),
        link(*daemon_ep),
        loop(link, params(), log) {}

  static app::ControlLoopParams params() {
    app::ControlLoopParams p;
    p.limits.max_duration_s = app::BenchSection{}.max_duration_s;
    return p;
  }

  // Runs the world for `seconds`, checking every loop cycle.
  void run(double seconds) {
    const long ticks = std::lround(seconds / kTruckDtS);
    for (long i = 0; i < ticks; ++i) {
      ++tick;
      clock.set(static_cast<double>(tick) * kTruckDtS);
      truck.step(clock.now());
      if (tick % 2 == 0) {
        loop.step(clock.now(), static_cast<std::uint64_t>(tick / 2));
        check_limits(loop.read_status());
      }
      forklift::core::LogEvent ev;
      while (log.pop(ev)) {
      }
    }
  }

  void check_limits(const app::LoopStatus& s) {
    const safety::Limits& lim = limits;
    const vehicle::CommandSet& c = s.sent;
    const double speed =
        c.drive.direction == vehicle::Direction::kReverse ? -c.drive.speed_mps : c.drive.speed_mps;
    const double fastest = *std::max_element(lim.max_speed_mps.begin(), lim.max_speed_mps.end());
    check(std::isfinite(speed) && std::abs(speed) <= fastest + kResolution);
    check(std::abs(c.steering.angle_rad) <= lim.max_steer_rad + kResolution);
    check(std::abs(c.mast.lift_velocity_mps) <= lim.max_lift_mps + kResolution);
    check(c.mast.tilt_angle_rad >= lim.min_tilt_rad - kResolution &&
          c.mast.tilt_angle_rad <= lim.max_tilt_rad + kResolution);
    if (previous) {
      const double hardest =
          std::max({lim.max_accel_mps2, lim.max_decel_mps2, lim.stop_decel_mps2});
      check(std::abs(speed - previous->speed) <= hardest * kLoopDtS + kResolution);
      check(std::abs(c.steering.angle_rad - previous->steer) <=
            lim.max_steer_rate_radps * kLoopDtS + kResolution);
      check(std::abs(c.mast.tilt_angle_rad - previous->tilt) <=
            lim.max_tilt_rate_radps * kLoopDtS + kResolution);
    }
    previous = Sent{speed, c.steering.angle_rad, c.mast.tilt_angle_rad};
    // The truck itself, whatever its actuators' lag: never faster than the fastest mode allows.
    const forklift::sim::ForkliftState& truth = truck.state();
    check(std::abs(truth.speed_mps) <= fastest + 0.05);
    check(std::abs(truth.steering_angle_rad) <= lim.max_steer_rad + 0.01);
  }

  struct Sent {
    double speed;
    double steer;
    double tilt;
  };

  forklift::hal::VirtualClock clock;
  forklift::hal::FakeCanBus bus;
  std::unique_ptr<forklift::hal::CanBus> daemon_ep;
  std::unique_ptr<forklift::hal::CanBus> truck_ep;
  forklift::sim::SimTruck truck;
  forklift::core::EventLog log;
  vehicle::VehicleLink link;
  app::ControlLoop loop;
  safety::Limits limits = params().safety_limits;
  app::BenchSection bench{};
  std::optional<Sent> previous;
  long tick = 0;
};

// What the server does with one line before its handler, then the handler's control part.
void answer(std::string_view line, Rig& rig) {
  nlohmann::json request;
  try {
    request = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception&) {
    return;  // answered "request is not JSON" / "number out of range"
  }
  if (!request.is_object() || !request.contains("cmd") || !request["cmd"].is_string()) return;
  // The reply is dumped as the server does: it must not throw on what the request carried.
  (void)request.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  try {
    const std::optional<nlohmann::json> reply =
        app::dispatch_control_request(request, rig.loop, rig.bench);
    if (reply) {
      check(reply->is_object() && reply->contains("ok") && (*reply)["ok"].is_boolean());
      (void)reply->dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
  } catch (const std::exception&) {
    // invalid_argument or the JSON library's type_error: an error reply
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = forklift::fuzz::text_of(data, size);
  Rig rig;
  rig.run(kSettleS);
  std::string_view rest = text;
  for (std::size_t n = 0; n < kMaxLines && !rest.empty(); ++n) {
    const std::size_t end = rest.find('\n');
    answer(rest.substr(0, end), rig);
    rest = end == std::string_view::npos ? std::string_view{} : rest.substr(end + 1);
    rig.run(kPerLineS);
  }
  rig.run(kTailS);
  return 0;
}
