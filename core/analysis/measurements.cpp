#include "core/analysis/measurements.h"

#include <algorithm>
#include <cmath>

#include "core/analysis/fits.h"
#include "core/analysis/flux.h"
#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {

std::vector<double> measurement_times(double t_first_s, double t_last_s, double window_s) {
  std::vector<double> times;
  for (int n = 0; n < 200; ++n) {
    const double t = 0.1 * std::pow(std::sqrt(2.0), n);  // SPEC §7
    if (t + window_s > t_last_s + 1e-9) break;
    if (t >= t_first_s - 1e-9) times.push_back(t);
  }
  return times;
}

std::vector<MeasurementRow> measure_transport(const ProfileSeries& series, const std::vector<double>& times_s,
                                              const std::vector<double>& radii_mm,
                                              double slope_half_window_mm, double flux_window_s) {
  std::vector<MeasurementRow> rows;
  if (series.t_s.size() < 2) return rows;
  const double tolerance = 0.5 * (series.t_s.back() - series.t_s.front()) / static_cast<double>(series.t_s.size() - 1);
  for (double t : times_s) {
    const std::size_t a = nearest_frame(series.t_s, t), b = nearest_frame(series.t_s, t + flux_window_s);
    if (std::abs(series.t_s[a] - t) > tolerance || b <= a) continue;
    for (double r : radii_mm) {
      const TransportAt at = transport_at(series.grid, series.h_mm[a], series.h_mm[b],
                                          series.t_s[b] - series.t_s[a], r, slope_half_window_mm);
      MeasurementRow row;
      row.t_s = series.t_s[a];  // the frame's own time (t_n to within half a frame)
      row.r_mm = r;
      row.h_mm = at.h_mm;
      row.slope = at.slope.slope;
      row.slope_window_clipped = at.slope.clipped;
      row.slope_window_lowest_h_mm = at.slope.lowest_h_mm;
      row.q_mm2_s = at.q_mm2_s;
      row.v_bar_mm_s = at.v_bar_mm_s;
      row.dt_s = series.t_s[b] - series.t_s[a];
      rows.push_back(row);
    }
  }
  return rows;
}

FitPoints fit_points(const std::vector<MeasurementRow>& rows) {
  FitPoints points;
  std::vector<double> radii;  // one group per analysis radius for the c0 error (fit_ndt_surface)
  for (const auto& row : rows) {
    auto at = std::find_if(radii.begin(), radii.end(), [&](double r) { return std::abs(r - row.r_mm) < 1e-9; });
    if (at == radii.end()) at = radii.insert(radii.end(), row.r_mm);
    const int group = std::isfinite(row.r_mm) ? static_cast<int>(at - radii.begin()) : -1;
    points.bulk.push_back({row.slope, row.h_mm, row.v_bar_mm_s});
    points.bulk.back().slope_window_lowest_h_mm = row.slope_window_lowest_h_mm;
    points.surface.push_back({row.slope, row.h_mm, row.v_t0_mm_s, row.v_t0_err_mm_s, row.v_t0_refusal, group,
                              row.slope_window_lowest_h_mm});
    points.layer.push_back({row.slope, row.h_mm, row.h_s_mm});
  }
  return points;
}

FitSet fit_measurements(std::vector<MeasurementRow>& rows, const FitOptions& options) {
  const auto [bulk, surface, layer] = fit_points(rows);
  NdtFitOptions ndt;
  ndt.v_vib_mm_s = options.v_vib_mm_s;
  ndt.min_h_mm = options.min_h_mm;
  ndt.reference_slope = options.reference_slope;

  FitSet fits;
  fits.ndt_bulk = fit_ndt_free(bulk, ndt);
  fits.ndt_bulk_mu_fixed = fit_ndt_mu_fixed(bulk, options.repose_slope, ndt);
  const bool from_bulk = options.surface_mu_from_bulk_fit && fits.ndt_bulk.ok;
  const double mu = from_bulk ? fits.ndt_bulk.parameters[1].value : options.repose_slope;
  fits.ndt_surface = fit_ndt_surface(surface, mu, ndt);
  const std::string mu_source = from_bulk ? "mu from ndt_bulk"
                                 : options.surface_mu_from_bulk_fit ? "the free bulk fit failed, so mu = repose slope"
                                                                    : "mu = repose slope";
  fits.ndt_surface.note = mu_source + "; " + fits.ndt_surface.note;
  fits.layer = fit_layer(layer);
  if (fits.layer.ok) {
    for (auto& row : rows) {
      row.v_bar_pred_mm_s = v_bar_predicted(row.v_t0_mm_s, fits.layer.parameters[0].value, row.slope);
    }
  }
  return fits;
}

}  // namespace pileflow::analysis
