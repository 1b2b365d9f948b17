#pragma once
// The surface slope |grad h| at r by a least-squares line over r ± half window (SPEC §7.2).
#include <cstddef>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

struct SlopeAt {
  double gradient = 0.0;  // dh/dr of the fitted line (negative on a flank that falls outward)
  double slope = 0.0;     // |dh/dr|, the s of SPEC §8; NaN when refused
  std::size_t points = 0;  // finite grid points in the window
  bool clipped = false;    // the window ran past the grid and was cut at its end
  // Lowest finite h in the window (NaN when it holds none): where the window reaches the
  // thinning edge of the pile or the bare disk, the line is biased (docs/analysis.md).
  double lowest_h_mm = 0.0;
};

// The window [r - half_window, r + half_window] is cut at the ends of the grid (clipped =
// true) rather than moved, so the line stays centred on the data nearest r. NaN points
// (dropouts, empty bins) are skipped. The slope is refused (NaN) when the finite points
// cover less than half of the nominal window's grid points or fewer than 3 remain.
SlopeAt slope_at(const ProfileGrid& grid, const std::vector<double>& h, double r_mm,
                 double half_window_mm);

// tan(theta_c) of a settled pile on a disk of radius R: one line over r in [0.2 R, 0.8 R]
// (SPEC §6.2), the same for our own runs and imported dumps.
double repose_slope_of(const ProfileGrid& grid, const std::vector<double>& h, double disk_radius_mm);

}  // namespace pileflow::analysis
