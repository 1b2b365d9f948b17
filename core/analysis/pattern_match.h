#pragma once
// Surface velocity from profiles alone by pattern matching (SPEC §7.7): the laboratory's
// method, also applied to simulated profiles sampled like the laser.
#include <cstddef>
#include <limits>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::analysis {

// How each 10 mm window is detrended before correlating. The study subtracts the
// least-squares line; that leaves the profile's curvature in the window, which is the
// same in both frames and pulls the match toward zero shift. The quadratic removes it
// (docs/analysis.md gives the measured bias of each; quadratic is the default).
enum class Detrend { linear, quadratic };
const char* to_string(Detrend detrend);

enum class WindowStatus {
  full,     // the nominal window and shift range fit inside the data
  shrunk,   // the half window was reduced so window + shift range fit
  refused,  // even the smallest allowed window does not fit
};
const char* to_string(WindowStatus status);

struct PatternOptions {
  double half_window_mm = 5.0;      // SPEC §7.7: a 10 mm window
  double min_half_window_mm = 2.0;  // below this a shrunk window is refused
  double max_shift_mm = 2.0;        // shifts searched in [-max, +max]
  double threshold = 0.4;           // keep matches with f_cc above this
  std::size_t intervals = 6;        // Dt_i = Dt_0 + i * frame interval, i = 1..intervals
  double dt0_s = 0.0;               // Dt_0 (see study_dt0_s)
  Detrend detrend = Detrend::quadratic;
};

// The study's Dt_0: 0.12, 0.08, 0.04, 0.00 s at r = 5, 15, 25, 35 mm, i.e. 0.14 - 0.004 r,
// held at zero beyond 35 mm (SPEC §7.7).
double study_dt0_s(double r_mm);

struct PatternInterval {
  double dt_s = 0.0;
  double shift_mm = std::numeric_limits<double>::quiet_NaN();  // outward is positive
  double correlation = std::numeric_limits<double>::quiet_NaN();  // f_cc at the peak
  bool kept = false;  // f_cc > threshold and the peak lies inside the search range
};

struct PatternMatch {
  double r_mm = 0.0;
  double t_s = 0.0;
  double velocity_mm_s = std::numeric_limits<double>::quiet_NaN();  // NaN when no match kept
  WindowStatus window = WindowStatus::full;
  double half_window_mm = 0.0;  // the half window used
  std::size_t kept = 0;
  std::vector<PatternInterval> intervals;
};

// SPEC §7.7 at r for the frame `frame` of the series: for each Dt_i, the shift dr
// maximising f_cc(dr) = Σ h'(r,t) h'(r+dr,t+Dt) / Σ h'(r,t)² over the window (each window
// detrended on its own; NaN points left out), located to a fraction of a pixel by a
// Gaussian (parabola in log f_cc; a plain parabola where a neighbour is <= 0) through the
// best integer shift and its neighbours; the velocity is the mean of
// dr_i / Dt_i weighted by f_cc². The later frame is the one nearest t + Dt_i, and its
// actual time difference is used.
PatternMatch match_surface(const ProfileSeries& series, std::size_t frame, double r_mm,
                           const PatternOptions& options);

// f_cc(dr) of SPEC §7.7 for two profiles on one grid at an integer shift of
// `shift_pixels`, over the window of half width half_window_mm around r. Exposed for tests.
double pattern_correlation(const ProfileGrid& grid, const std::vector<double>& first,
                           const std::vector<double>& later, double r_mm, double half_window_mm,
                           long shift_pixels, Detrend detrend);

}  // namespace pileflow::analysis
