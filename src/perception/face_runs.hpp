#pragma once
// A pallet face seen edge-on in one scan is a row of columns (blocks or stringers) with the
// slots between them; what stands beside it in the same plane (a rack upright, the next pallet
// of a row, a fence post) is more runs of returns along the same line. This splits the returns
// along a face line into those runs, so the detector can take the three consecutive runs that
// make a pallet instead of everything on the line.
#include <cstddef>
#include <span>

namespace forklift::perception {

struct FaceRun {
  double lo_m = 0.0;  // along the face line, from the line's reference point (positive = left)
  double hi_m = 0.0;
  std::size_t points = 0;
};

// Sorts `along` (positions of returns along the line) in place and splits it where two
// neighbours are more than `gap_m` apart. Writes the runs right to left (ascending) into `out`
// and returns how many there are; more runs than `out` holds are counted but not written.
std::size_t split_into_runs(std::span<double> along, double gap_m, std::span<FaceRun> out);

// The gap between returns that separates two runs: wider than any gap a dropout or two leave
// inside a column (2.5 point spacings) and never narrower than `floor_m`.
double run_gap(double spacing_m, double floor_m = 0.03);

}  // namespace forklift::perception
