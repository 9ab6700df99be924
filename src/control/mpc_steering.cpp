#include "control/mpc_steering.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace forklift::control {
namespace mpc {

ErrorModel discretise(double speed_mps, double wheelbase_m, double lead_m, double time_constant_s,
                      double sample_time_s) {
  const double v = speed_mps, l = wheelbase_m, d = lead_m, t = sample_time_s;
  // The wheel over the step, for a command u held from delta0:
  //   delta(s) = u + (delta0 - u) e^(-s / tau),
  // and its first and second integrals over the step:
  //   int delta = u T + (delta0 - u) i1,  int int delta = u T^2 / 2 + (delta0 - u) i2,
  //   i1 = tau (1 - e^(-T / tau)),  i2 = tau (T - i1);  both 0 without a lag.
  const double tau = time_constant_s > 0.0 ? time_constant_s : 0.0;
  const double decay = tau > 0.0 ? std::exp(-t / tau) : 0.0;
  const double i1 = tau > 0.0 ? -tau * std::expm1(-t / tau) : 0.0;
  const double i2 = tau * (t - i1);
  // e_theta gains (v / L) int delta; e_y gains v int e_theta + (d v / L) int delta.
  ErrorModel m;
  m.a << 1.0, v * t, v * v / l * i2 + d * v / l * i1,  //
      0.0, 1.0, v / l * i1,                            //
      0.0, 0.0, decay;
  m.b << v * v / l * (0.5 * t * t - i2) + d * v / l * (t - i1), v / l * (t - i1), 1.0 - decay;
  return m;
}

void validate(const SteeringGeometry& g, const MpcConfig& c) {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("MpcSteering: ") + what);
  };
  require(g.wheelbase_m > 0.0 && std::isfinite(g.wheelbase_m), "wheelbase_m must be > 0");
  require(g.lead_m >= 0.0 && std::isfinite(g.lead_m), "lead_m must be >= 0");
  require(g.max_steer_rad > 0.0 && std::isfinite(g.max_steer_rad), "max_steer_rad must be > 0");
  require(g.max_steer_rate_radps > 0.0 && std::isfinite(g.max_steer_rate_radps),
          "max_steer_rate_radps must be > 0");
  require(c.sample_time_s > 0.0 && std::isfinite(c.sample_time_s), "sample_time_s must be > 0");
  require(c.actuator_time_constant_s >= 0.0 && std::isfinite(c.actuator_time_constant_s),
          "actuator_time_constant_s must be >= 0");
  require(c.lateral_weight_per_m2 >= 0.0 && std::isfinite(c.lateral_weight_per_m2),
          "lateral_weight_per_m2 must be >= 0");
  require(c.axle_lateral_weight_per_m2 >= 0.0 && std::isfinite(c.axle_lateral_weight_per_m2),
          "axle_lateral_weight_per_m2 must be >= 0");
  require(c.heading_weight_per_rad2 >= 0.0 && std::isfinite(c.heading_weight_per_rad2),
          "heading_weight_per_rad2 must be >= 0");
  require(c.steer_weight_per_rad2 >= 0.0 && std::isfinite(c.steer_weight_per_rad2),
          "steer_weight_per_rad2 must be >= 0");
  require(c.increment_weight_per_rad2 > 0.0 && std::isfinite(c.increment_weight_per_rad2),
          "increment_weight_per_rad2 must be > 0");
  require(c.min_model_speed_mps > 0.0 && std::isfinite(c.min_model_speed_mps),
          "min_model_speed_mps must be > 0");
  require(c.model_speed_tolerance >= 0.0 && std::isfinite(c.model_speed_tolerance),
          "model_speed_tolerance must be >= 0");
  require(c.max_qp_iterations >= 1, "max_qp_iterations must be >= 1");
}

}  // namespace mpc

template class BasicMpcSteering<kMpcPredictionSteps, kMpcControlSteps>;

}  // namespace forklift::control
