#pragma once
// A number for JSON output: finite values as themselves, NaN and infinities as null (JSON
// has no NaN), so a missing value never reads as a number.
#include <cmath>

#include <nlohmann/json.hpp>

namespace pileflow::util {

inline nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace pileflow::util
