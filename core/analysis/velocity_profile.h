#pragma once
// The velocity profile inside the pile (SPEC §7.5) and its exponential fit (SPEC §7.6).
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

struct VelocityBin {
  double depth_mm = 0.0;        // bin centre in z' = h(r) - z
  double velocity_mm_s = 0.0;   // mean outward horizontal velocity of its grains
  double std_error_mm_s = std::numeric_limits<double>::quiet_NaN();  // sd / sqrt(n); NaN for one grain
  std::size_t grains = 0;
};

struct VelocityProfile {
  double t_a_s = 0.0, t_b_s = 0.0;
  double r_mm = 0.0;
  double h_mm = 0.0;            // h(r) the depths are measured from
  std::vector<VelocityBin> bins;  // by increasing depth; only bins holding grains
};

// SPEC §7.5. Grains present in both frames (matched by id) whose mean position over the
// window lies in the column around r — planar: |x| within r ± w/2 on both flanks,
// outward displacement sign(x) dx; axisymmetric: the annulus r ± w/2, displacement along
// the radial unit vector — are binned by the depth of their mean centre below h(r),
// z' = h(r) - z, in bins [k d, (k+1) d) (k < 0 for centres above the smoothed surface).
// velocity = displacement / (t_b - t_a); the window should span whole vibration periods so
// the shaking cancels. h(r) is read from h_profile_on_grid (e.g. the mean profile over the
// window). The geometry is the grid's.
VelocityProfile velocity_profile(const GrainFrame& a, const GrainFrame& b,
                                 const std::vector<double>& h_profile_on_grid, const ProfileGrid& grid,
                                 double r_mm, double column_width_mm, double grain_d_mm);

struct SurfaceFlow {
  double v_t0_mm_s = std::numeric_limits<double>::quiet_NaN();
  double v_t0_err_mm_s = std::numeric_limits<double>::quiet_NaN();
  double h_s_mm = std::numeric_limits<double>::quiet_NaN();
  double h_s_err_mm = std::numeric_limits<double>::quiet_NaN();
  std::size_t points = 0;
  bool ok = false;
  std::string note;  // why it was refused
};

// SPEC §7.6: v(z') = v_t0 exp(-z'/h_s) on the bins with z' < h/2, only for h > 5 d.
// Bins are weighted by their grain count (equal scatter per grain assumed); the errors
// are scaled by the residuals.
SurfaceFlow fit_exponential(const VelocityProfile& profile, double grain_d_mm);

}  // namespace pileflow::analysis
