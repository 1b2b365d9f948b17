#pragma once
// Replicate runs (different seeds): spread of each fitted parameter and a pooled fit.
#include <map>
#include <string>
#include <vector>

#include "core/analysis/simulation.h"

namespace pileflow::analysis {

struct Spread {
  double mean = not_available;
  double sd = not_available;  // sample standard deviation (n - 1)
  double se = not_available;  // sd / sqrt(n)
  std::size_t n = 0;          // finite values
};

// NaN values are left out.
Spread spread(const std::vector<double>& values);

struct ReplicateSummary {
  // spread[fit name][parameter name], over the replicates whose fit is ok.
  std::map<std::string, std::map<std::string, Spread>> spread;
  FitSet pooled;  // the fits over all replicates' rows together
  std::size_t replicates = 0;
};

ReplicateSummary combine_replicates(const std::vector<AnalysisResult>& replicates, const FitOptions& options);

}  // namespace pileflow::analysis
