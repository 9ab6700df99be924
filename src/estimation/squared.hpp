#pragma once
// x * x: the filters' variances from standard deviations.

namespace forklift::estimation {

inline double squared(double v) {
  return v * v;
}

}  // namespace forklift::estimation
