#pragma once
// One simulated truck (the `sim:truck` device): the forklift model and its drive-by-wire gateway
// built from one configuration. The daemon steps it on its simulation thread at kStepRateHz; any
// rate whose period divides 10 ms (the fastest DBC cycle) keeps the feedback rates exact, and the
// stopping distances of docs/sim-truck.md assume a period of at most kStepPeriodS.
#include <cstdint>

#include "hal/can_bus.hpp"
#include "sim/dbw_gateway.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::sim {

struct SimTruckConfig {
  ForkliftModelParams model{};
  DbwGatewayParams gateway{};
  std::uint64_t seed = 1;  // the yaw-rate gyro's noise
  // Start pose in the site frame (a scenario's [start]) and mast.
  double start_x_m = 0.0;
  double start_y_m = 0.0;
  double start_yaw_rad = 0.0;
  double start_mast_height_m = 0.0;  // 0: the lowest
};

class SimTruck {
 public:
  static constexpr double kStepRateHz = 100.0;
  static constexpr double kStepPeriodS = 1.0 / kStepRateHz;

  // The bus must outlive the truck.
  SimTruck(hal::CanBus& bus, const SimTruckConfig& config)
      : model_(config.model, config.seed), gateway_(bus, config.gateway, model_) {
    model_.set_pose(config.start_x_m, config.start_y_m, config.start_yaw_rad);
    if (config.start_mast_height_m > 0.0) model_.set_mast(config.start_mast_height_m, 0.0);
  }
  SimTruck(const SimTruck&) = delete;
  SimTruck& operator=(const SimTruck&) = delete;

  void step(double now_s) { gateway_.step(now_s); }

  [[nodiscard]] const ForkliftState& state() const { return model_.state(); }
  [[nodiscard]] const DbwGatewayStatus& status() const { return gateway_.status(); }
  [[nodiscard]] const ForkliftModel& model() const { return model_; }
  // For fault injection (e-stop, override, manual key, actuator fault).
  [[nodiscard]] DbwGateway& gateway() { return gateway_; }

 private:
  ForkliftModel model_;  // declared first: the gateway holds a reference to it
  DbwGateway gateway_;
};

}  // namespace forklift::sim
