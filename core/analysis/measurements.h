#pragma once
// The table of SPEC §7 at the analysis points (r, t_n) and the fits of SPEC §8 over it.
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "core/analysis/fit_result.h"
#include "core/analysis/fits.h"
#include "core/analysis/frame.h"

namespace pileflow::analysis {

constexpr double not_available = std::numeric_limits<double>::quiet_NaN();

// One row of measurements.csv (t_s,r_mm,h_mm,slope,q_mm2_s,v_bar_mm_s,v_t0_mm_s,h_s_mm,
// v_t0_err_mm_s,slope_window_lowest_h_mm); NaN where a value is unavailable. The rest goes
// to fits.json.
struct MeasurementRow {
  double t_s = not_available;
  double r_mm = not_available;
  double h_mm = not_available;
  double slope = not_available;
  double q_mm2_s = not_available;
  double v_bar_mm_s = not_available;
  double v_t0_mm_s = not_available;  // grains (simulation) or pattern matching (laboratory)
  double h_s_mm = not_available;
  double v_t0_err_mm_s = not_available;
  double h_s_err_mm = not_available;
  double v_bar_pred_mm_s = not_available;  // SPEC §8 consistency check, from the layer fit
  double dt_s = not_available;             // actual flux window between the two frames
  bool slope_window_clipped = false;
  double slope_window_lowest_h_mm = not_available;  // lowest h in the slope window (SlopeAt)
  std::string v_t0_refusal{};  // why the pattern match gave no v_t0 (laboratory); empty otherwise
};

// t_n = 0.1 sqrt(2)^n s (n = 0, 1, ...) with t_first <= t_n and t_n + window <= t_last.
std::vector<double> measurement_times(double t_first_s, double t_last_s, double window_s);

// SPEC §7.2–§7.4 at every (t_n, r): the frame nearest t_n and the one nearest
// t_n + flux_window give q; h and the slope come from their mean; a row's t_s is the first
// frame's time. Rows are ordered by t then r. A t_n whose frames are missing from the series is skipped.
std::vector<MeasurementRow> measure_transport(const ProfileSeries& series, const std::vector<double>& times_s,
                                              const std::vector<double>& radii_mm,
                                              double slope_half_window_mm, double flux_window_s);

// The points the fits of SPEC §8 take from the rows, one per row in row order: v_bar and
// v_t0 against the slope (v_t0 grouped by analysis radius for its error) and h_s / h. The
// per-job fits and the study's tables across jobs (study.h) both build them here.
struct FitPoints {
  std::vector<TransportPoint> bulk, surface;
  std::vector<LayerPoint> layer;
};
FitPoints fit_points(const std::vector<MeasurementRow>& rows);

struct FitSet {
  FitResult ndt_bulk;           // c, mu free
  FitResult ndt_bulk_mu_fixed;  // c with mu = repose slope
  FitResult ndt_surface;        // c0 with mu from ndt_bulk (or the repose slope, see note)
  FitResult layer;              // a
  // The four in this order, for everything that writes or sends each of them.
  std::array<const FitResult*, 4> all() const { return {&ndt_bulk, &ndt_bulk_mu_fixed, &ndt_surface, &layer}; }
};

struct FitOptions {
  double v_vib_mm_s = 0.0;
  double repose_slope = 0.0;
  double min_h_mm = 0.0;  // points thinner than this are refused as too thin
  double reference_slope = not_available;  // NaN: median admitted slope
  // Which mu the surface fit uses: the free bulk fit's (simulation, SPEC §8) or the
  // repose slope (laboratory, where mu is fixed throughout).
  bool surface_mu_from_bulk_fit = true;
};

// All four fits of SPEC §8 over the rows (indices in the fits refer to rows), and fills
// each row's v_bar_pred from the layer fit.
FitSet fit_measurements(std::vector<MeasurementRow>& rows, const FitOptions& options);

}  // namespace pileflow::analysis
