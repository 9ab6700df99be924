#pragma once
// What the range noise allows for one scan of a flat face: the Cramér-Rao lower bound on the
// orientation and offset of a line fitted to the returns of rays that hit it.
//
// Model: ray i leaves the sensor along the exact unit direction u_i and hits the line
// n(phi) . (p - C) = c0 (normal n, tangent t, C a reference point on the face) at range
// r_i = (c0 + n . C) / (n . u_i); the measured range is r_i + e_i with e_i ~ N(0, sigma^2).
// With s_i = t . (p_i - C) (position along the face) and cos(a_i) = |n . u_i| (incidence),
//   dr_i/dc0 = 1 / cos(a_i),   dr_i/dphi = -s_i / cos(a_i),
// so the Fisher information is J = sum_i w_i [[s_i^2, -s_i], [-s_i, 1]] with
// w_i = 1 / (sigma cos(a_i))^2: each point counts with its perpendicular noise sigma cos(a_i).
// Any unbiased estimator then has
//   var(phi) >= 1 / sum_i w_i (s_i - s_w)^2             (s_w: the w-weighted mean of s),
//   var(c0)  >= sum_i w_i s_i^2 / (sum w sum w s^2 - (sum w s)^2),
// the second being the offset of the line at C (the depth of the face centre).
#include <span>

namespace forklift::perception {

struct FaceRay {
  double s_m = 0.0;            // where the ray meets the face, along the face from C
  double cos_incidence = 1.0;  // |cos| of the angle between the ray and the face normal
};

struct LineBound {
  int points = 0;
  double sigma_yaw_rad = 0.0;   // infinity with fewer than two distinct points
  double sigma_offset_m = 0.0;  // at C; infinity with fewer than two distinct points
};

// sigma_m: the range noise (standard deviation along each ray).
LineBound line_fit_bound(std::span<const FaceRay> rays, double sigma_m);

// Point spacing along a face at `centre` (sensor frame) with unit normal (nx, ny), for beams
// `increment_rad` apart; the incidence is floored at cos = 0.25 (about 75 deg).
double face_spacing(double centre_x, double centre_y, double nx, double ny, double increment_rad);

}  // namespace forklift::perception
