#pragma once
// Follows a planned Path (control/reeds_shepp.hpp) with the rear-steered truck: steering from the
// path's curvature plus feedback on one controlled point, a speed profile that stops exactly at
// every cusp and at the end, and a wait at standstill before each change of direction. One step()
// per control period; step() never allocates and never looks back along the path.
//
// The controlled point depends on the direction (see the derivation in path_tracker.cpp): driving
// forward it may be anywhere ahead of the drive axle (by default the tine heel); reversing it must
// be BEHIND the axle by more than k_theta / k_y, or no gains hold the truck on the path.
#include <cstddef>

#include "control/reeds_shepp.hpp"
#include "geometry/pose2.hpp"
#include "hal/result.hpp"

namespace forklift::control {

// steer = atan(L * curvature) - (k_y * atan(e_y / 1 m) + k_theta * e_theta), with e_y the
// controlled point's offset to the left of its reference (the same point of the truck placed on
// the path) and e_theta the heading error, both in the path's heading frame.
struct TrackingGains {
  double k_y = 2.0;             // rad per rad of atan(e_y / 1 m)
  double k_theta = 2.5;         // rad per rad
  double point_ahead_m = 0.45;  // controlled point ahead of the drive axle (negative: behind)
};

struct PathTrackerConfig {
  double wheelbase_m = 1.6;
  double max_steer_rad = 1.1;         // command limit; a 1.5 m radius needs 0.82 rad
  double max_steer_rate_radps = 0.7;  // command slew limit, below the supervisor's 0.8 rad/s

  // Forward: the tine heel; linearised per metre travelled s^2 + (d k_y + k_theta)/L s + k_y/L
  // (natural frequency 1.1 /m, damping 0.95). Reverse: 2 m behind the axle (more than
  // k_theta / k_y = 0.5 m is needed), s^2 + (b k_y - k_theta)/L s + k_y/L (damping 0.84).
  TrackingGains forward{2.0, 2.5, 0.45};
  TrackingGains reverse{2.0, 1.0, -2.0};

  // Speed (magnitudes; the sign comes from the path).
  double max_speed_mps = 0.5;          // cruise
  double accel_mps2 = 0.5;             // ramp of the command when speeding up
  double decel_mps2 = 0.4;             // profile to stop at a cusp or the end
  double creep_speed_mps = 0.05;       // least speed while short of a stop point
  double stop_tolerance_m = 0.02;      // a stop this close to the point counts as reached
  double standstill_speed_mps = 0.01;  // |measured speed| below this: stopped, may reverse
  // The drive's first-order lag: after a zero command the truck coasts about speed x lag, so the
  // braking profile and the stop aim that much early. Set it to the drive's time constant: with 0
  // the truck overshoots its stops by about 0.1 m (measured on sim::ForkliftModel, 0.4 s).
  double speed_lag_s = 0.4;
  // Tight curvature: the speed keeps the lateral acceleration below this over the preview
  // (0.47 m/s on a 1.5 m radius).
  double max_lateral_accel_mps2 = 0.15;
  double curvature_preview_m = 0.5;
  // A step of curvature cannot be steered at once: the feed-forward is the mean curvature over
  // this length, a ramp the wheel can follow...
  double feedforward_window_m = 0.2;
  // ...centred this many seconds of travel ahead of the truck, as the wheel follows its command
  // late (actuator lag, slew limit).
  double feedforward_lead_s = 0.2;
  // A Reeds-Shepp path changes curvature at once, which no wheel can: the truck slows so that the
  // wheel, slewing at max_steer_rate_radps, reaches every angle the path needs within this
  // preview by the time the truck is half a feed-forward window past where it is needed, and
  // waits for the wheel where it must (after a cusp, from one full lock to the other).
  double steer_preview_m = 1.5;
  // The wheel away from the wanted angle (feed-forward and feedback) slows the truck: full speed
  // below `slow` (also what the preview above leaves to the feedback), none above `stop`.
  double steer_error_slow_rad = 0.05;
  double steer_error_stop_rad = 0.2;
  // Samples searched ahead of the progress for the nearest point (2 m at the default step).
  std::size_t search_window_samples = 40;
};

// Checks what the derivation needs: positive gains, the forward point ahead of -k_theta/k_y and
// the reverse point behind it, positive limits.
Result<void> validate(const PathTrackerConfig& config);

struct TrackerCommand {
  double speed_mps = 0.0;      // signed target speed (negative = reverse)
  double steer_rad = 0.0;      // positive turns left driving forward
  bool at_cusp = false;        // stopping or stopped to change direction
  bool done = false;           // stopped at the end of the path (or no path)
  double cross_track_m = 0.0;  // drive axle left of the path
  double remaining_m = 0.0;    // along the path to its end
};

class PathTracker {
 public:
  explicit PathTracker(const PathTrackerConfig& config) : config_(config) {}

  // Follows `path` from its first sample, where the truck should stand (plan from where it is:
  // the progress only searches search_window_samples ahead). Keeps a pointer: `path` must outlive
  // the tracking.
  void start(const Path& path);

  // One control period of dt_s: the drive-axle pose (site frame), the measured signed speed and
  // steering angle. The first step after start() slews from the measured angle (0 if NaN); a
  // non-finite pose commands a stop and holds the wheel. Allocation-free.
  TrackerCommand step(const geometry::Pose2& axle_pose, double measured_speed_mps,
                      double measured_steer_rad, double dt_s);

  [[nodiscard]] bool done() const { return phase_ == Phase::kDone; }
  // Index of the sample the progress has reached.
  [[nodiscard]] std::size_t progress_index() const { return index_; }
  [[nodiscard]] const PathTrackerConfig& config() const { return config_; }

 private:
  enum class Phase { kDriving, kStopping, kDone };

  // Where the axle is along the current run.
  struct Progress {
    geometry::Pose2 reference;  // path pose at the projection
    double s_m = 0.0;           // path arc length at the projection
    double cross_track_m = 0.0;
  };

  // The steering the path asks for, in its two parts.
  struct Steering {
    double feed_forward_rad = 0.0;
    double feedback_rad = 0.0;
  };

  Progress project(const geometry::Pose2& axle);
  [[nodiscard]] Steering steering(const geometry::Pose2& axle, const Progress& p,
                                  double speed_mps) const;
  [[nodiscard]] double speed_wanted(const Progress& p, const Steering& steer, double to_stop_m,
                                    double coast_m, double wheel_rad, double dt_s) const;
  [[nodiscard]] double steerable_speed(const Progress& p, const Steering& steer, double coast_m,
                                       double wheel_rad) const;
  [[nodiscard]] double mean_curvature(double from_m, double to_m) const;
  [[nodiscard]] double max_abs_curvature(double from_m, double to_m) const;
  [[nodiscard]] double to_stop_m(const Progress& p) const;
  void begin_run(std::size_t first);
  double slew_steer(double wanted_rad, double dt_s);

  PathTrackerConfig config_;
  const Path* path_ = nullptr;
  Phase phase_ = Phase::kDone;
  std::size_t index_ = 0;      // progress: the path sample at or behind the axle's projection
  std::size_t run_begin_ = 0;  // the current run of one direction: [run_begin_, run_end_]
  std::size_t run_end_ = 0;    // the next cusp or the last sample
  int direction_ = 1;
  bool steer_known_ = false;  // false until the first step has set steer_rad_
  double steer_rad_ = 0.0;    // last command
  double speed_mps_ = 0.0;    // last speed command magnitude (for the acceleration ramp)
};

}  // namespace forklift::control
