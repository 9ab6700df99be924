#pragma once
// Truck-bed detection from the left and right vertical scans (seed 000, section VI): the points
// above the ground estimate, DISTFIND for the bed's distance, the band [d, d + epsilon] searched
// from 5 m above the ground for the bed height, then left/right consistency and a coarse prior.
// Buffers are allocated in the constructor; detect() does not allocate.
#include <cstdint>
#include <optional>
#include <vector>

#include "hokuyo/scan.hpp"
#include "perception/closest_edge.hpp"

namespace forklift::perception {

// Where a vertically scanning lidar sits on the carriage (vehicle frame) and how its angles run.
struct VerticalLidarMount {
  double x_m = 0.0;        // forward of the vehicle origin
  double y_m = 0.0;        // left
  double z_m = 1.0;        // above the ground (moves with the carriage)
  double pitch_rad = 0.0;  // elevation of the sensor's angle 0 (mast tilt), positive = up
  bool angle_up = true;    // sensor angles increase upwards
};

struct TruckPrior {
  double height_min_m = 0.90;
  double height_max_m = 1.70;
  double distance_min_m = 0.5;  // vehicle-frame x of the bed edge
  double distance_max_m = 9.0;
  double yaw_rad = 0.0;  // expected heading of the bed (from the gesture), vehicle frame
  double yaw_tolerance_rad = 0.35;
  // The gesture's centre (vehicle frame); when set, the bed position is where the ray towards it
  // meets the bed edge, as in the paper; otherwise the midpoint of the two scan points.
  std::optional<Vec2> gesture;
};

struct TruckDetectorConfig {
  VerticalLidarMount left{0.0, 0.45, 1.0, 0.0, true};
  VerticalLidarMount right{0.0, -0.45, 1.0, 0.0, true};
  double ground_z_m = 0.0;        // current ground estimate
  double ground_margin_m = 0.15;  // points this far above it count as "above the ground"
  double min_forward_m = 0.2;     // ignore returns from the truck's own structure
  double nu_distance = 3.0;
  double nu_height = 2.0;
  double band_m = 0.10;          // epsilon: narrower than a pallet set 0.2 m back on the bed
  double search_height_m = 5.0;  // the band is searched downwards from this height
  std::size_t min_points = 3;
  // Left vs right. Each plane's own pitch error (a mount is good to a few tenths of a degree, and
  // the vertical LIDARs are not calibrated) moves its height by range x angle: the allowed
  // difference grows with the distance, 1 cm per metre (0.57 deg between the two planes).
  double max_height_difference_m = 0.06;
  double max_height_difference_per_m = 0.01;
  // Beyond the paper: the bed distance refined as the median of the face returns, and, when the
  // sensor sits below the bed top, the height taken from the bracket of rays around the edge: the
  // highest ray that hit the vertical face and the next ray up, which went over the edge. The
  // estimate is the midpoint of their heights at the face distance (error within half a ray
  // spacing, instead of up to one spacing for the highest return).
  bool refine = true;
  // A return is on the vertical face when its forward distance is within this of the face
  // distance: 3 sigma of the UTM-30LX's range noise (10 mm below 10 m).
  double face_tolerance_m = 0.03;
  TruckPrior prior;
};

struct TruckSide {
  bool ok = false;
  const char* reason = "";
  double distance_m = 0.0;  // f1/f3: forward distance of the bed edge from this sensor
  double height_m = 0.0;    // f2/f4: bed height above the ground
  Vec2 point{0.0, 0.0};     // z_left / z_right: the edge point in the vehicle frame (x, y)
  std::size_t above_ground = 0;
  std::size_t band_points = 0;
  // How the height was found: the edge bracket (sensor below the bed top), or the deck returns.
  bool bracketed = false;
};

// The edge bracket: a sensor at height sensor_h_m sees a vertical face at forward distance
// face_m; the highest ray on the face has elevation low_rad, the next ray up (which went over the
// edge) high_rad. The edge lies between the two rays' heights at the face; returns the midpoint.
double edge_bracket_height(double sensor_h_m, double face_m, double low_rad, double high_rad);

// The top of a vertical face in a vertical scan: its highest ray (scan step), the face's forward
// distance (median of its rays) and how many rays up the first one over the edge is (1, or 2 past
// a mixed pixel).
struct FaceTop {
  std::size_t step = 0;
  double distance_m = 0.0;
  int rays_over = 1;
};

// The bed's edge in a vertical scan from below it: the rays in elevation order grouped in runs of
// consecutive rays within tolerance_m of the run's first forward distance (one stray ray inside a
// run is passed over when the ray after it is back on the face); the highest run of two or more
// rays whose median lies within tolerance_m of edge_m (DISTFIND's distance) and whose next rays go
// over it. A pallet and its load standing on the bed a few centimetres behind the edge lie in the
// band [d, d + epsilon] and their top is the band's top, but they are not at the edge's distance;
// a bumper under the bed is, but the bed's face is above it. A run that the rays above are
// blocked from going over is not an edge. `scratch` holds at least the scan's count. Nothing when
// no run qualifies.
std::optional<FaceTop> face_top_at_edge(const hokuyo::Scan& scan, const VerticalLidarMount& mount,
                                        double edge_m, double min_forward_m, double tolerance_m,
                                        std::vector<double>& scratch);

struct TruckDetection {
  bool detected = false;
  const char* reason = "";
  double height_m = 0.0;
  double x_m = 0.0;  // bed edge position, vehicle frame
  double y_m = 0.0;
  double yaw_rad = 0.0;  // direction into the bed (perpendicular to its edge)
  TruckSide left, right;
};

class TruckDetector {
 public:
  explicit TruckDetector(TruckDetectorConfig config = {});
  TruckDetection detect(const hokuyo::Scan& left, const hokuyo::Scan& right);
  TruckSide detect_side(const hokuyo::Scan& scan, const VerticalLidarMount& mount);
  [[nodiscard]] const TruckDetectorConfig& config() const { return config_; }
  // Where the sensors are now (they ride on the carriage) and what the estimate expects.
  void reconfigure(const VerticalLidarMount& left, const VerticalLidarMount& right,
                   const TruckPrior& prior) {
    config_.left = left;
    config_.right = right;
    config_.prior = prior;
  }

 private:
  TruckDetectorConfig config_;
  EdgeWorkspace ws_;
  std::vector<Vec2> above_, band_;
  std::vector<std::uint16_t> above_step_;  // scan step of each point of above_
  std::vector<double> face_x_;
};

}  // namespace forklift::perception
