#pragma once
// What the continuum model needs to predict a pile's relaxation (SPEC §10), in laboratory
// units (mm, s, mm/s), and what it returns.
#include <cstddef>
#include <variant>
#include <vector>

#include "core/analysis/frame.h"
#include "core/ndt/implicit_step.h"

namespace pileflow::ndt {

// A triangle (planar) or cone (axisymmetric), apex over the centre:
// h(r) = slope * max(0, base_radius - r).
struct Cone {
  double slope = 0.45;
  double base_radius_mm = 40.0;
};

// A measured or simulated profile, e.g. the stored profile of a settled DEM pile, on its
// own grid (NaN entries are bridged by linear interpolation; beyond the last sample the
// height goes linearly to zero at the disk edge).
struct SampledProfile {
  analysis::ProfileGrid grid;
  std::vector<double> h_mm;
};

using InitialProfile = std::variant<Cone, SampledProfile>;

struct Problem {
  analysis::Geometry geometry = analysis::Geometry::planar;
  TransportLaw law;             // c, mu, v_vib (SPEC §8)
  double disk_radius_mm = 40.0;
  std::size_t cells = 400;      // finite-volume cells on [0, R]
  InitialProfile initial = Cone{};
  double duration_s = 5.0;
  double sample_rate_hz = 50.0;   // output frames at t = k / rate, from t = 0
  double max_time_step_s = 5e-3;  // backward-Euler step (shortened to divide a frame)
  // The output grid: bins of this width centred at (i + 1/2) * width out to the disk
  // radius, like the DEM profiles (SPEC §7.1).
  double output_bin_mm = 0.5;
  NewtonSettings newton;
};

struct SolveProgress {
  double sim_time_s = 0.0;
  double fraction = 0.0;  // of duration_s
};

struct SolveStats {
  std::size_t steps = 0;             // accepted backward-Euler steps
  std::size_t newton_iterations = 0;
  std::size_t step_halvings = 0;     // steps retried shorter after Newton failed
  double time_step_s = 0.0;          // nominal step
};

struct Solution {
  analysis::ProfileSeries profiles;   // on the output grid, one frame per sample
  analysis::ProfileSeries cell_profiles;  // the same frames on the solver's own cells
  std::vector<double> volume;          // pile volume per frame (mm^2 planar, both flanks; mm^3)
  std::vector<double> outflow_volume;  // cumulative volume lost over the edge per frame
  SolveStats stats;
};

}  // namespace pileflow::ndt
