#pragma once
// Small operations on a profile sampled on a ProfileGrid.
#include <cstddef>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

// h at r by linear interpolation between the two grid points around r; NaN outside the
// grid or when either neighbour is NaN.
double value_at(const ProfileGrid& grid, const std::vector<double>& h, double r_mm);

// Point-by-point mean of two profiles on the same grid (NaN where either is NaN).
std::vector<double> mean_profile(const std::vector<double>& a, const std::vector<double>& b);

// The volume under a profile by the midpoint rule over its grid points (each standing for
// a bin of one pitch): planar 2 * sum h dr (both flanks, mm^2 per unit width),
// axisymmetric sum h 2 pi r dr (mm^3). NaN points (empty bins) count as zero height.
double profile_volume(const ProfileGrid& grid, const std::vector<double>& h);

// Index of the time in the increasing list t_s nearest t (ties go to the earlier).
std::size_t nearest_frame(const std::vector<double>& t_s, double t);

}  // namespace pileflow::analysis
