#pragma once
// Planar poses (x, y, yaw) and the few operations every layer above needs: composing, inverting,
// expressing a pose or point in another frame, wrapping angles. Conventions of CONTRACTS.md: x
// forward, y left, yaw counter-clockwise from x, radians. Header-only, constexpr-free but
// allocation-free.
#include <cmath>
#include <numbers>

namespace forklift::geometry {

// Degrees <-> radians, for configuration files and reports (the code works in radians).
inline constexpr double kDegToRad = std::numbers::pi / 180.0;
inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// An angle in (-pi, pi].
inline double wrap_angle(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

struct Point2 {
  double x_m = 0.0;
  double y_m = 0.0;
};

// The pose of a frame B in a frame A: B's origin in A and the angle from A's x axis to B's.
struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

inline bool finite(const Pose2& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad);
}

// a * b: the pose of C in A, given B in A (`a`) and C in B (`b`).
inline Pose2 compose(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m,
          wrap_angle(a.yaw_rad + b.yaw_rad)};
}

// The pose of A in B, given B in A.
inline Pose2 inverse(const Pose2& p) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  return {-c * p.x_m - s * p.y_m, s * p.x_m - c * p.y_m, wrap_angle(-p.yaw_rad)};
}

// `b` (a pose in A) expressed in the frame `a` (also in A): inverse(a) * b.
inline Pose2 relative(const Pose2& a, const Pose2& b) {
  return compose(inverse(a), b);
}

// A point given in frame B, expressed in A (B's pose in A is `frame`).
inline Point2 transform(const Pose2& frame, const Point2& p) {
  const double c = std::cos(frame.yaw_rad), s = std::sin(frame.yaw_rad);
  return {frame.x_m + c * p.x_m - s * p.y_m, frame.y_m + s * p.x_m + c * p.y_m};
}

// A point given in A, expressed in B (B's pose in A is `frame`).
inline Point2 inverse_transform(const Pose2& frame, const Point2& p) {
  const double c = std::cos(frame.yaw_rad), s = std::sin(frame.yaw_rad);
  const double dx = p.x_m - frame.x_m, dy = p.y_m - frame.y_m;
  return {c * dx + s * dy, -s * dx + c * dy};
}

// The pose `distance_m` ahead of `p` along its own x axis.
inline Pose2 ahead(const Pose2& p, double distance_m) {
  return {p.x_m + distance_m * std::cos(p.yaw_rad), p.y_m + distance_m * std::sin(p.yaw_rad),
          p.yaw_rad};
}

// Linear interpolation between two poses (yaw along the shorter way), t in [0, 1].
inline Pose2 interpolate(const Pose2& a, const Pose2& b, double t) {
  return {a.x_m + t * (b.x_m - a.x_m), a.y_m + t * (b.y_m - a.y_m),
          wrap_angle(a.yaw_rad + t * wrap_angle(b.yaw_rad - a.yaw_rad))};
}

}  // namespace forklift::geometry
