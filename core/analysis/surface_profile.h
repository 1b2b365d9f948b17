#pragma once
// The surface profile h(r) of a grain frame (SPEC §7.1).
#include <cstddef>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

// Heights on bins r_i = (i + 0.5) * bin_mm, i < bins, in mm above the floor top.
struct SurfaceProfile {
  ProfileGrid grid;
  std::vector<double> raw_mm;  // highest grain top per bin (flank/sector mean), NaN = empty
  std::vector<double> h_mm;    // 5-bin centred moving average of raw_mm, NaN = no data
};

// SPEC §7.1. A bin holds the grains whose centre lies in it (|x| in 2D, sqrt(x²+y²) in
// 3D); only grain tops z + d/2 above the floor (> 0) count.
// - planar: each flank (x < 0 mirrored, x >= 0) is binned and smoothed on its own; the
//   profile is the mean of the flanks where both have a value, the one flank where only
//   one has (a one-sided pile edge), NaN where neither has.
// - axisymmetric: ring i is cut into n_i = max(1, round(2 pi r_i / grain_d_mm)) sectors;
//   the ring's raw height is the mean of the highest top in each sector that holds a
//   grain. Empty sectors are left out of the mean (they occur only where the pile thins
//   out at its edge); a ring with no grain at all is NaN.
// The moving average runs over the finite raw values among the 5 bins i-2..i+2 (fewer at
// the ends of the grid) and is NaN when fewer than 3 of them are finite.
SurfaceProfile surface_profile(const GrainFrame& frame, Geometry geometry, double bin_mm,
                               std::size_t bins, double grain_d_mm);

// The profile grid of a pile on a disk of radius R with largest grain diameter d: bins of
// width d centred at (i + 0.5) d, i < ceil(R / d). Our own grain frames and imported dumps
// (core/job/dump_job.h) are both profiled on it with pile_profile.
ProfileGrid pile_profile_grid(Geometry geometry, double disk_radius_mm, double grain_d_mm);
// surface_profile(frame, grid.geometry, d, grid.size, d).h_mm on that grid.
std::vector<double> pile_profile(const GrainFrame& frame, const ProfileGrid& grid, double grain_d_mm);

// The 5-bin centred moving average used above, on its own.
std::vector<double> moving_average_5(const std::vector<double>& raw);

}  // namespace pileflow::analysis
