#include "perception/face_runs.hpp"

#include <algorithm>

namespace forklift::perception {

std::size_t split_into_runs(std::span<double> along, double gap_m, std::span<FaceRun> out) {
  if (along.empty()) return 0;
  std::sort(along.begin(), along.end());
  std::size_t count = 0;
  FaceRun run{along[0], along[0], 1};
  const auto emit = [&] {
    if (count < out.size()) out[count] = run;
    ++count;
  };
  for (std::size_t i = 1; i < along.size(); ++i) {
    if (along[i] - run.hi_m > gap_m) {
      emit();
      run = FaceRun{along[i], along[i], 0};
    }
    run.hi_m = along[i];
    ++run.points;
  }
  emit();
  return count;
}

double run_gap(double spacing_m, double floor_m) {
  return std::max(floor_m, 2.5 * spacing_m);
}

}  // namespace forklift::perception
