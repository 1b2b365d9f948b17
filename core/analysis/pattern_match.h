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

// Why a match (one interval, or the whole surface velocity at (r, t)) was not used.
// docs/analysis.md gives each criterion with the measurements that set its threshold.
enum class MatchRefusal {
  none,               // kept
  no_correlation,     // no finite f_cc (the window holds too few finite points)
  too_many_dropouts,  // interval: dropouts in either frame's window above max_dropout_fraction
  at_search_edge,     // interval: best shift within edge_margin_px of +-max_shift
  below_threshold,    // interval: f_cc at the peak <= threshold
  peak_not_distinct,  // interval: a separate maximum reaches max_second_peak_ratio of the peak
  inconsistent,       // interval: its velocity disagrees with the median of the others
  window_clipped,     // match: the usable window (inside the disk and the grid, pile at least
                      // min_layer_mm thick, no dropout) is below min_window_fraction of nominal
  too_few_intervals,  // match: fewer than min_intervals intervals kept
  below_pixel,        // match: |velocity| x the longest kept Dt_i is under min_displacement_px
                      // pixels: a shift that small is not told from a standing pattern
  not_moving,         // match: |velocity| within 2 sigma of zero (a standing pattern looks the same)
  against_flux,       // match: velocity against the measured flux by more than 2 sigma
  slower_than_bulk,   // match: slower than the depth-averaged velocity q/h by more than 2 sigma
};
const char* to_string(MatchRefusal reason);

struct PatternOptions {
  double half_window_mm = 5.0;      // SPEC §7.7: a 10 mm window
  double min_half_window_mm = 2.0;  // below this a shrunk window is refused
  double max_shift_mm = 2.0;        // shifts searched in [-max, +max]
  double threshold = 0.4;           // keep matches with f_cc above this (SPEC §7.7)
  std::size_t intervals = 6;        // Dt_i = Dt_0 + i * frame interval, i = 1..intervals
  double dt0_s = 0.0;               // Dt_0 (see study_dt0_s)
  Detrend detrend = Detrend::quadratic;
  // The criteria below are measured in docs/analysis.md ("Which matches are kept").
  double max_second_peak_ratio = 0.7;  // a second maximum above this fraction of the peak: not distinct
  long edge_margin_px = 2;             // best shift must lie this many pixels inside the range
  double max_dropout_fraction = 0.2;   // of the window, in either frame of an interval
  double min_window_fraction = 0.5;    // usable part of the nominal window
  double min_layer_mm = 0.0;           // thinner pile (bare disk) is left out of the window
  double disk_radius_mm = std::numeric_limits<double>::infinity();  // data beyond it are left out
  // An interval is inconsistent when its shift differs from median velocity * Dt_i by more
  // than max(consistency_px pixels, consistency_fraction * |median velocity * Dt_i|).
  double consistency_px = 2.0;
  double consistency_fraction = 0.25;
  std::size_t min_intervals = 3;       // kept intervals needed for a velocity
  double min_displacement_px = 1.0;    // resolved displacement over the longest kept interval
};

// The study's Dt_0: 0.12, 0.08, 0.04, 0.00 s at r = 5, 15, 25, 35 mm, i.e. 0.14 - 0.004 r,
// held at zero beyond 35 mm (SPEC §7.7).
double study_dt0_s(double r_mm);

struct PatternInterval {
  double dt_s = 0.0;
  double shift_mm = std::numeric_limits<double>::quiet_NaN();  // outward is positive
  double correlation = std::numeric_limits<double>::quiet_NaN();  // f_cc at the peak
  // Highest f_cc outside the peak's lobe (where f_cc stays above half the peak), over the peak.
  double second_peak_ratio = std::numeric_limits<double>::quiet_NaN();
  double dropout_fraction = 0.0;  // the larger of the two frames' dropout fractions in the window
  MatchRefusal refusal = MatchRefusal::no_correlation;
  bool kept = false;  // refusal == none
};

struct PatternMatch {
  double r_mm = 0.0;
  double t_s = 0.0;
  double velocity_mm_s = std::numeric_limits<double>::quiet_NaN();  // NaN when refused
  // Standard error of velocity_mm_s: the spread of the kept intervals' dr_i / Dt_i over
  // sqrt(their number), floored at a tenth of a pixel over the mean Dt.
  double velocity_err_mm_s = std::numeric_limits<double>::quiet_NaN();
  // The f_cc²-weighted mean before the resolution and flux criteria (below_pixel,
  // judge_against_flux); NaN when the intervals alone refused the match.
  double matched_velocity_mm_s = std::numeric_limits<double>::quiet_NaN();
  WindowStatus window = WindowStatus::full;
  double half_window_mm = 0.0;  // the half window used
  double usable_fraction = 0.0;  // usable points of the first frame's window over the nominal window's
  std::size_t kept = 0;
  MatchRefusal refusal = MatchRefusal::none;
  std::vector<PatternInterval> intervals;
};

// SPEC §7.7 at r for the frame `frame` of the series: for each Dt_i, the shift dr
// maximising f_cc(dr) = Σ h'(r,t) h'(r+dr,t+Dt) / Σ h'(r,t)² over the window (each window
// detrended on its own; NaN points, points beyond the disk and points of the first frame
// thinner than min_layer_mm left out), located to a fraction of a pixel by a Gaussian
// (parabola in log f_cc; a plain parabola where a neighbour is <= 0) through the best
// integer shift and its neighbours. Each interval is judged (MatchRefusal); the velocity is
// the mean of the kept dr_i / Dt_i weighted by f_cc², with its standard error, and is
// refused (below_pixel) when it moves the pattern less than min_displacement_px pixels over
// the longest kept interval. The later frame is the one nearest t + Dt_i, and its actual
// time difference is used.
PatternMatch match_surface(const ProfileSeries& series, std::size_t frame, double r_mm,
                           const PatternOptions& options);

// The criteria that need the bulk measurement at the same (r, t): a surface velocity
// within 2 velocity_err of zero (no motion resolved: the fixed pattern of the sensor or of
// a bare disk matches the same way), against the flux q, or slower than the depth-averaged v_bar = q / h (the surface is the
// fastest layer, SPEC §7.6), each by more than 2 velocity_err, refuses the match (its
// velocity becomes NaN; matched_velocity_mm_s keeps the value). NaN q or v_bar skip the test.
void judge_against_flux(PatternMatch& match, double q_mm2_s, double v_bar_mm_s);

// f_cc(dr) of SPEC §7.7 for two profiles on one grid at an integer shift of
// `shift_pixels`, over the window of half width half_window_mm around r. Exposed for tests.
double pattern_correlation(const ProfileGrid& grid, const std::vector<double>& first,
                           const std::vector<double>& later, double r_mm, double half_window_mm,
                           long shift_pixels, Detrend detrend);

}  // namespace pileflow::analysis
