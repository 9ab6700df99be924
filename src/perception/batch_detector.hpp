#pragma once
// Batch detection over mast heights (seed 000, section V): single-scan detections taken at several
// tine heights are searched for a run, contiguous in height, that spans a height consistent with
// pallet slots and whose members agree in Mahalanobis distance. The run's averaged detection, its
// covariance and the height band of the slots are the output. Fixed capacity, no allocation.
#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "perception/pallet_detector.hpp"

namespace forklift::perception {

struct BatchConfig {
  // Single-scan measurement noise of (x, y, yaw) for the Mahalanobis test.
  double sigma_x_m = 0.02;
  double sigma_y_m = 0.02;
  double sigma_yaw_rad = 0.02;
  double gate_chi2 = 11.34;  // chi-square, 3 degrees of freedom, 99 %
  std::size_t min_detections = 3;
  // The heights the run covers: a slot is 89-122 mm high (GMA, EPAL); scans 1-2 cm apart see it
  // over at least a few centimetres and never much more than its height.
  double min_span_m = 0.02;
  double max_span_m = 0.16;
};

struct BatchResult {
  bool detected = false;
  const char* reason = "";
  PalletDetection mean;                                  // averaged over the run
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of the mean (x, y, yaw)
  double slot_bottom_m = 0.0;  // lowest and highest tine height in the run
  double slot_top_m = 0.0;
  std::size_t used = 0;
};

class BatchDetector {
 public:
  static constexpr std::size_t kCapacity = 256;  // a 0.2 m sweep at 0.05 m/s and 40 Hz is 160
  explicit BatchDetector(BatchConfig config = {}) : config_(config) {}

  void clear() { count_ = 0; }
  // Adds one single-scan result (detected or not) taken with the tines at `height_m`; false when
  // full.
  bool add(double height_m, const PalletDetection& detection);
  [[nodiscard]] BatchResult evaluate() const;
  [[nodiscard]] std::size_t size() const { return count_; }

 private:
  struct Entry {
    double height_m;
    PalletDetection detection;
  };
  BatchConfig config_;
  std::array<Entry, kCapacity> entries_{};  // sorted by height
  std::size_t count_ = 0;
};

}  // namespace forklift::perception
