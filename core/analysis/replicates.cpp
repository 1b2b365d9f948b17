#include "core/analysis/replicates.h"

#include <cmath>

namespace pileflow::analysis {

Spread spread(const std::vector<double>& values) {
  Spread s;
  double sum = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) sum += v, ++s.n;
  }
  if (s.n == 0) return s;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n < 2) return s;
  double squares = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) squares += (v - s.mean) * (v - s.mean);
  }
  s.sd = std::sqrt(squares / static_cast<double>(s.n - 1));
  s.se = s.sd / std::sqrt(static_cast<double>(s.n));
  return s;
}

ReplicateSummary combine_replicates(const std::vector<AnalysisResult>& replicates, const FitOptions& options) {
  ReplicateSummary summary;
  summary.replicates = replicates.size();
  std::map<std::string, std::map<std::string, std::vector<double>>> values;
  std::vector<MeasurementRow> pooled_rows;
  for (const auto& run : replicates) {
    for (const FitResult* fit : run.fits.all()) {
      auto& by_parameter = values[fit->name];
      for (const auto& p : fit->parameters) by_parameter[p.name].push_back(fit->ok ? p.value : not_available);
    }
    pooled_rows.insert(pooled_rows.end(), run.measurements.begin(), run.measurements.end());
  }
  for (const auto& [fit_name, by_parameter] : values) {
    for (const auto& [parameter, list] : by_parameter) summary.spread[fit_name][parameter] = spread(list);
  }
  summary.pooled = fit_measurements(pooled_rows, options);
  return summary;
}

}  // namespace pileflow::analysis
