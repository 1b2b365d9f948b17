#include "core/analysis/fit_result.h"

namespace pileflow::analysis {

const char* to_string(Refusal reason) {
  switch (reason) {
    case Refusal::non_finite: return "non-finite";
    case Refusal::too_thin: return "too thin";
    case Refusal::thin_slope_window: return "slope window reaches thin pile";
    case Refusal::slope_at_or_above_mu: return "s >= mu";
    case Refusal::non_positive_slope: return "s <= 0";
    case Refusal::surface_match_refused: return "surface match refused";
  }
  return "unknown";
}

const FittedParameter* FitResult::parameter(const std::string& parameter_name) const {
  for (const auto& p : parameters) {
    if (p.name == parameter_name) return &p;
  }
  return nullptr;
}

}  // namespace pileflow::analysis
