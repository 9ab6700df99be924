#pragma once
// Turns operator bench commands (forkliftctl jog / mast / stop) into setpoints. Each motion
// command holds for its duration and then expires to standstill: a bench command never outlives
// its --for, and a new command replaces the previous one of its kind. Pure, explicit time.
#include <cstdint>

namespace forklift::control {

// Which speed limits a jog runs under; approach and insertion are the bench's way of driving
// towards a pallet, and need the tine LIDAR (the supervisor stops the truck when it goes quiet).
enum class JogMode : std::uint8_t { kTravel, kApproach, kInsertion };

struct OperatorCommand {
  enum class Kind : std::uint8_t { kJog, kMast, kStop, kReset };  // kReset: for the supervisor
  Kind kind = Kind::kStop;
  double speed_mps = 0.0;  // jog: signed, positive forward
  double steer_rad = 0.0;  // jog: rear steering angle, positive turns left going forward
  JogMode mode = JogMode::kTravel;
  bool has_lift = false;  // mast: lift velocity given
  double lift_mps = 0.0;
  bool has_tilt = false;  // mast: tilt target given
  double tilt_rad = 0.0;
  double duration_s = 0.0;  // jog / mast: how long the command holds
};

struct Setpoint {
  double speed_mps = 0.0;  // signed
  double steer_rad = 0.0;
  double lift_mps = 0.0;
  double tilt_rad = 0.0;            // target tilt; held after a mast command expires
  bool motion = false;              // a jog is in force (false = stand still with the brake)
  JogMode mode = JogMode::kTravel;  // of the jog in force
};

struct BenchLimits {
  double max_speed_mps = 1.5;
  double max_steer_rad = 1.2;
  double max_lift_mps = 0.3;
  double max_tilt_rad = 0.14;
  double max_duration_s = 30.0;
};

class BenchCommander {
 public:
  explicit BenchCommander(const BenchLimits& limits) : limits_(limits) {}

  // Applies a command received at now_s. Values beyond the limits are clamped.
  void apply(const OperatorCommand& command, double now_s);
  // Drops every motion command (a stop from outside: safety, shutdown).
  void cancel();
  // The setpoint in force at now_s.
  [[nodiscard]] Setpoint setpoint(double now_s) const;
  // Seconds the jog still holds (0 when none).
  [[nodiscard]] double jog_remaining_s(double now_s) const;

 private:
  BenchLimits limits_;
  double jog_until_s_ = 0.0;
  double jog_speed_mps_ = 0.0;
  double jog_steer_rad_ = 0.0;
  JogMode jog_mode_ = JogMode::kTravel;
  double lift_until_s_ = 0.0;
  double lift_mps_ = 0.0;
  double tilt_rad_ = 0.0;
  bool jog_active_ = false;
  bool lift_active_ = false;
};

}  // namespace forklift::control
