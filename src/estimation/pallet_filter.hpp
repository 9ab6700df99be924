#pragma once
// The pallet's pose in the site frame as a Kalman filter (seed 000, section V: initialised by
// batch detection, updated by every single-scan detection). State: the front-face centre (x, y),
// the yaw into the pallet, and the two slot centres along the face (offsets from the face centre,
// positive = left). A pallet does not move; what does move is the truck's idea of where it is:
// odometry drifts, so between detections the estimate's covariance grows with the truck's motion
// (its along/across slip per metre and heading drift rotate the world about the truck). A
// detection too far from the estimate (squared Mahalanobis distance over the chi-square gate) is
// counted and not used; a run of them means the estimate went wrong, and the filter starts again
// from the newest detection. Fixed-size Eigen: nothing allocates.
#include <Eigen/Core>
#include <cstdint>

#include "geometry/pose2.hpp"

namespace forklift::estimation {

inline constexpr int kPalletStates = 5;
using PalletVector = Eigen::Matrix<double, kPalletStates, 1>;
using PalletMatrix = Eigen::Matrix<double, kPalletStates, kPalletStates>;

// One single-scan detection placed in the site frame (geometry::place_in_site).
struct PalletMeasurement {
  double stamp_s = 0.0;
  geometry::Pose2 face;        // front-face centre; yaw into the pallet
  double left_center_m = 0.0;  // slot centres along the face from its centre, positive = left
  double right_center_m = 0.0;
  double range_m = 1.0;        // sensor to face centre: the noise grows with it
};

struct PalletFilterConfig {
  // Single-scan noise (1 sigma) = base + per_m x range: depth (along the pallet's axis), lateral
  // (along the face), yaw, and each slot centre. Defaults from the detector's measured spread
  // (docs/perception.md: lateral p95 <= 10 mm within 5 m, yaw p95 0.4-0.7 deg at 1-3 m).
  double sigma_depth_m = 0.004;
  double sigma_depth_per_m = 0.002;
  double sigma_lateral_m = 0.004;
  double sigma_lateral_per_m = 0.003;
  double sigma_yaw_rad = 0.003;
  double sigma_yaw_per_m = 0.002;
  double sigma_slot_m = 0.010;
  double sigma_slot_per_m = 0.004;
  // The site frame drifts with the truck (odometry): per metre driven along and across the
  // truck's path, heading per metre and per second (gyro).
  double drift_along_per_m = 0.02;
  double drift_across_per_m = 0.01;
  double drift_yaw_per_m = 0.002;
  double drift_yaw_per_s = 0.0003;
  double gate_chi2 = 15.09;  // chi-square, 5 degrees of freedom, 99 %
  std::uint32_t reinit_after_rejections = 15;
  // A restart takes only a detection turned less than this from the estimate: a run of
  // detections of another face (a side, a face seen from behind) must not become the pallet.
  double reinit_max_yaw_change_rad = 0.35;
};

enum class PalletUpdate : std::uint8_t { kAccepted, kRejected, kReinitialised, kNotInitialised };

class PalletFilter {
 public:
  explicit PalletFilter(const PalletFilterConfig& config = {}) : config_(config) {}

  void initialise(const PalletMeasurement& m, const PalletMatrix& covariance);
  void reset() { initialised_ = false; }
  // The truck moved (odometry): from `before` to `after`, heel poses in the site frame, over
  // dt_s. Grows the covariance as the frame's drift would.
  void predict(const geometry::Pose2& before, const geometry::Pose2& after, double dt_s);
  PalletUpdate update(const PalletMeasurement& m);

  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const PalletVector& state() const { return x_; }
  [[nodiscard]] const PalletMatrix& covariance() const { return p_; }
  [[nodiscard]] geometry::Pose2 face() const { return {x_(0), x_(1), x_(2)}; }
  // The line the tines' centre line must follow: through the midpoint of the slot centres,
  // along the pallet's yaw, origin on the face.
  [[nodiscard]] geometry::Pose2 slot_line() const;
  // 1-sigma of the slot line's lateral position and of the yaw.
  [[nodiscard]] double lateral_sigma_m() const;
  [[nodiscard]] double yaw_sigma_rad() const { return std::sqrt(p_(2, 2)); }
  [[nodiscard]] std::uint64_t accepted() const { return accepted_; }
  [[nodiscard]] std::uint64_t rejected() const { return rejected_; }
  [[nodiscard]] std::uint64_t reinitialisations() const { return reinits_; }
  [[nodiscard]] double last_update_s() const { return last_update_s_; }
  [[nodiscard]] double last_mahalanobis2() const { return last_d2_; }
  // The measurement covariance the filter assigns to `m` (exposed for batch initialisation).
  [[nodiscard]] PalletMatrix measurement_covariance(const PalletMeasurement& m) const;

 private:
  PalletFilterConfig config_;
  PalletVector x_ = PalletVector::Zero();
  PalletMatrix p_ = PalletMatrix::Identity();
  bool initialised_ = false;
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t reinits_ = 0;
  std::uint32_t rejections_in_a_row_ = 0;
  double last_update_s_ = 0.0;
  double last_d2_ = 0.0;
};

}  // namespace forklift::estimation
